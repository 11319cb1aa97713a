"""Artifacts as a score: metrics and tables read them, plot artifacts draws found vs time
(median and interquartile band, early ends held), the report adds them; runs from
before artifacts are refused by the figure in one line and shown as '–' in tables."""

import json

from typer.testing import CliRunner

from cli import app
from tests.analysis.helpers import eval_run
from tests.test_cli_worlds import one_line_error
from toolkit.analysis.artifacts import artifact_data
from toolkit.analysis.metrics import episode_metrics
from toolkit.analysis.report import write_report
from toolkit.analysis.runs import load_runs
from toolkit.analysis.tables import groups, summary_rows
from toolkit.rundir import read_run

# Four artifacts on world "u"; 100-step episodes of 0.5 s (helpers.SIM).
CFE = [{"world": "u", "area": 100.0, "total": 4, "found_at": (0, 10, 40)},
       {"world": "u", "area": 90.0, "total": 4, "found_at": (20, 30)},
       {"world": "u", "area": 80.0, "total": 4, "found_at": (5, 6, 7, 8)},
       {"world": "u", "area": 70.0, "total": 4, "found_at": ()}]
# random: collides early (step 30 of 100) with 1 found; the others find nothing
RND = [{"world": "u", "area": 10.0, "steps": 30, "collisions": 1, "total": 4, "found_at": (2,)},
       {"world": "u", "area": 10.0, "total": 4}]


def test_metrics_and_tables_read_artifacts(tmp_path):
    cfe = eval_run(tmp_path / "cfe", "camera-frontier", CFE)
    old = eval_run(tmp_path / "old", "map-frontier", CFE, artifacts=False)
    m = episode_metrics(read_run(cfe).columns, {"max_steps": 100, "dt": 0.5, "camera_range": 5.0, "v_max": 0.6})
    assert m.artifacts.tolist() == [3.0, 2.0, 4.0, 0.0] and m.artifacts_total.tolist() == [4.0] * 4
    rows = summary_rows(groups(load_runs([cfe, old], "eval", "test")))
    assert rows[0]["artifacts"].n == 4 and rows[0]["artifacts"].mean == 2.25 and rows[0]["artifacts"].max == 4.0
    assert rows[0]["artifacts_total"] == 4
    assert rows[1]["artifacts"].n == 0 and rows[1]["artifacts_total"] == 0  # written before artifacts


def test_found_vs_time_median_band_and_held_early_ends(tmp_path):
    runs = load_runs([eval_run(tmp_path / "cfe", "camera-frontier", CFE), eval_run(tmp_path / "rnd", "random", RND)],
                     "eval", "test")
    data = artifact_data(runs)
    (cfe, rnd), = data["worlds"].values()
    assert data["notes"] == []  # one world, one setting
    assert cfe["total"] == 4 and cfe["t"][-1] == 50.0
    # at step 9 the four counts are 1, 0, 4, 0 (sorted 0, 0, 1, 4): median 0.5; numpy's
    # linear quartiles at positions 0.75 and 2.25: 0 and 1 + 0.25 * 3 = 1.75
    assert (cfe["median"][9], cfe["q25"][9], cfe["q75"][9]) == (0.5, 0.0, 1.75)
    # at the end: 3, 2, 4, 0 -> median 2.5, mean 2.25
    assert cfe["median"][-1] == 2.5 and cfe["mean"][-1] == 2.25
    # the collided episode keeps its one artifact to the end of the budget: mean 0.5
    assert rnd["mean"][-1] == 0.5 and rnd["final"].tolist() == [1.0, 0.0]


def test_plot_artifacts_command_and_refusals(tmp_path):
    cfe = eval_run(tmp_path / "cfe", "camera-frontier", CFE)
    rnd = eval_run(tmp_path / "rnd", "random", RND)
    out = tmp_path / "a.png"
    r = CliRunner().invoke(app, ["plot", "artifacts", str(cfe), str(rnd), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "u: CFE 2.2, random 0.5 of 4 artifacts (mean found by the end)" in r.stdout
    assert out.is_file() and out.with_suffix(".pdf").is_file()
    side = json.loads(out.with_suffix(".json").read_text())
    (c, d) = side["worlds"]["u"]
    assert c["name"] == "CFE" and c["final_mean"] == 2.25 and c["median_at_s"] == {"50": 2.5}  # the 50 s budget
    assert d["mean_at_s"] == {"50": 0.5}
    assert len(side["inputs"]) == 2
    old = eval_run(tmp_path / "old", "camera-frontier", CFE, artifacts=False)
    one_line_error(CliRunner().invoke(app, ["plot", "artifacts", str(old), "--out", str(tmp_path / "b.png")]),
                   "has no artifacts_found curves")
    none = eval_run(tmp_path / "none", "camera-frontier", [{"world": "u", "area": 1.0}])
    one_line_error(CliRunner().invoke(app, ["plot", "artifacts", str(none), "--out", str(tmp_path / "b.png")]),
                   "none of these runs' worlds has artifacts")
    assert not (tmp_path / "b.png").exists()


def test_report_has_an_artifacts_column_and_figure(tmp_path):
    cfe = eval_run(tmp_path / "cfe", "camera-frontier", CFE)
    rnd = eval_run(tmp_path / "rnd", "random", RND)
    old = eval_run(tmp_path / "old", "map-frontier", CFE, artifacts=False, sim={"lidar_range": 10.0})
    out = tmp_path / "rep" / "REPORT.md"
    out.parent.mkdir()
    write_report([cfe, rnd, old], out)
    text = out.read_text()
    assert "](REPORT_artifacts0.png)" in text and (out.parent / "REPORT_artifacts0.json").is_file()
    assert not (out.parent / "REPORT_artifacts1.png").exists()  # the old run's setting has no artifacts
    cfe_row = next(line for line in text.splitlines() if line.startswith("| u |") and "| CFE" in line)
    # found 3, 2, 4, 0 of 4: mean 2.25, bootstrap interval [0.75, 3.5] (seed 0), one decimal
    assert cfe_row.endswith("| 2.2 [0.8, 3.5] of 4 |"), cfe_row
    old_row = next(line for line in text.splitlines() if line.startswith("| u |") and "| MFE" in line)
    assert old_row.split("|")[-2].strip() == "–"
