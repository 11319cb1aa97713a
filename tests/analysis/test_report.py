"""The report: tables beside the paper's figures, linked figures, provenance."""

import pytest

from tests.analysis.helpers import eval_run, three_episodes, train_run
from toolkit.analysis.report import write_report
from toolkit.errors import AutosearchError
from toolkit.provenance import file_sha256


def test_report_tables_figures_provenance(tmp_path):
    eps = [{"world": "u", "area": 100.0, "alpha": 0.4}, {"world": "u", "area": 60.0, "alpha": 0.6}]
    paths = []
    for lr in (100.0, 10.0):
        paths.append(eval_run(tmp_path / f"cfe{lr:g}", "camera-frontier", eps, sim={"lidar_range": lr}))
        paths.append(eval_run(tmp_path / f"mfe{lr:g}", "map-frontier", [{**e, "area": e["area"] / 2} for e in eps],
                              sim={"lidar_range": lr}))
    paths.append(eval_run(tmp_path / "oracle", "oracle-camera-frontier", [{**e, "area": 2 * e["area"]} for e in eps]))
    paths.append(train_run(tmp_path / "train", [{"world": "u", "area": 100.0}] * 3))
    out = tmp_path / "rep" / "REPORT.md"
    out.parent.mkdir()
    written = write_report(paths, out)
    assert written[-1] == out
    names = sorted(p.name for p in out.parent.iterdir())
    for fig in ("fig7", "sensitivity", "fig8", "compare0", "compare1"):
        assert {f"REPORT_{fig}.png", f"REPORT_{fig}.pdf", f"REPORT_{fig}.json"} <= set(names), fig
        assert f"](REPORT_{fig}.png)" in out.read_text()
    text = out.read_text()
    # the paper's figures, but none of ours beside them: world u is not the paper's
    assert "| **CFE, paper** | Fig. 7, Urban Circuit Practice 03" in text and "| 2.38 | 3.34 |" in text
    assert "| CFE, ours | no run on urban_circuit_practice_03: see the next table | – |" in text
    assert f"(every metric is in the next): {tmp_path / 'cfe100'} (CFE on u);" in text
    # every metric per world: CFE at LiDAR 100 m has A/T (100 + 60) / 2 / 50 s = 1.60 m^2/s
    assert "| u | – | CFE (LiDAR 100 m) | 2 | 1.60 [1.20, 2.00] | 2.00 |" in text
    # CFE searches half of what the oracle does: oracle fraction 0.50 (paired: the same starts)
    assert "| 0.50 [0.50, 0.50] |" in text
    # sensitivity: CFE twice MFE at both ranges
    assert "| **all worlds** |" not in text  # one world: no pooled row beyond its kind
    assert "2.00 [2.00, 2.00] (1.60 / 0.80)" in text
    assert "exceeds the physical bound of 6.16 m²/s" in text
    # the training run's average beside the paper's DRL: 100 m^2 / 50 s = 2 m^2/s
    # (its setting: what differs from the paper's protocol, a 100-step budget)
    assert (f"| DRL (PPO), ours (training) | {tmp_path / 'train'}: last 3 episodes, u | 100 steps | 2.00 [2.00, 2.00] "
            "| 2.00 |") in text
    for p in paths:
        assert file_sha256(p / "episodes.csv") in text and file_sha256(p / "manifest.json") in text
    # an existing report is kept without --force; with it, replaced
    with pytest.raises(AutosearchError, match="already exists"):
        write_report(paths, out)
    assert write_report(paths, out, force=True)[-1] == out


def test_report_refuses_before_writing(tmp_path):
    cfe = eval_run(tmp_path / "cfe", "camera-frontier", three_episodes())
    mfe = eval_run(tmp_path / "mfe", "map-frontier", three_episodes())
    out = tmp_path / "REPORT.md"
    (tmp_path / "REPORT_fig7.pdf").write_text("mine")
    with pytest.raises(AutosearchError, match="REPORT_fig7.pdf"):
        write_report([cfe, mfe], out)
    assert not out.exists() and not (tmp_path / "REPORT_fig7.png").exists()
    assert (tmp_path / "REPORT_fig7.pdf").read_text() == "mine"


UCP03 = "urban_circuit_practice_03"
PAPER_SIM = {"max_steps": 1000}  # with helpers.SIM: the paper's protocol (0.5 s steps, fixed start, its sensors)


def test_paper_table_only_from_the_papers_world_and_protocol(tmp_path):
    def on(world, areas, **kw):
        return [{"world": world, "area": a, "start": (1.0 + k, 2.0, 0.0), **kw} for k, a in enumerate(areas)]

    cfe = eval_run(tmp_path / "cfe", "camera-frontier", on(UCP03, [1000.0, 1500.0]), sim=PAPER_SIM,
                   config={"alpha_range": [0.25, 0.75]})
    fixed = eval_run(tmp_path / "cfe05", "camera-frontier", on(UCP03, [1200.0, 1200.0]), sim=PAPER_SIM,
                     config={"alpha_range": [0.5, 0.5]})
    guide = eval_run(tmp_path / "guide", "guide-follower", on(UCP03, [2000.0, 1000.0]), sim=PAPER_SIM)
    proc = eval_run(tmp_path / "proc", "camera-frontier", on("tunnel100_test_000", [900.0]), sim=PAPER_SIM,
                    config={"alpha_range": [0.25, 0.75]})
    mfe = eval_run(tmp_path / "mfe", "map-frontier", [{**e, "start": (7.0, 7.0, 1.0)} for e in on(UCP03, [800.0])],
                   sim={**PAPER_SIM, "random_start": True})
    out = tmp_path / "R.md"
    write_report([cfe, fixed, guide, proc, mfe], out)
    text = out.read_text()
    # A/T = A / 500 s: CFE 2 and 3 m^2/s, mean 2.50; at alpha 0.5: 2.40; the guide follower 4 and 2
    assert "| CFE, ours | urban_circuit_practice_03 | fixed start, α U(0.25, 0.75) | 2.50 [2.00, 3.00] | 3.00 | " \
           "2.50 [2.00, 3.00] | 2 |" in text
    assert "| CFE, ours | urban_circuit_practice_03 | fixed start, α 0.5 | 2.40 [2.40, 2.40] | 2.40 |" in text
    assert "| guide follower, ours (not in the paper) | urban_circuit_practice_03 | fixed start | 3.00 [2.00, 4.00] " \
           "| 4.00 |" in text
    # MFE ran the paper's world from random starts: not beside the paper, and the table says why
    assert ("| MFE, ours | run on urban_circuit_practice_03 with random start, not the paper's protocol: see the "
            "next table |") in text
    assert f"(every metric is in the next): {proc} (CFE on tunnel100_test_000); {mfe} (MFE with random start)." in text
    assert "tunnel100_test_000" not in text.split("## Ours beside the paper")[1].split("| method |")[1].split(
        "Not comparable")[0]
    # the mix is said at the top
    assert (f"- The runs ran on different worlds ({cfe}, {fixed}, {guide}, {mfe} on urban_circuit_practice_03; {proc} "
            "on tunnel100_test_000): compare them only where they share worlds.") in text
    assert "- The runs differ in simulator settings (random_start): each row and legend names its setting." in text
    # paired: CFE against the guide follower from the same starts: (1000 + 1500) / (2000 + 1000) = 0.83; resampling
    # the pairs gives 0.5 (both first), 1.5 (both second) or 0.83, a quarter, a quarter and a half of the time
    assert (f"| CFE (fixed start, α U(0.25, 0.75)): {cfe} | guide follower (fixed start): {guide} | 1 | 2 | 1250 | "
            "1500 | 0.83 [0.50, 1.50] |") in text
    paired = text.split("## Paired comparisons")[1].split("\n## ")[0]
    assert str(proc) not in paired and str(mfe) not in paired  # other world; other starts
    # three pairs of the three runs from the same starts: CFE and CFE at 0.5, CFE and the guide, CFE at 0.5 and the guide
    assert paired.count("\n| CFE") + paired.count("\n| guide") == 3
    # provenance names the fixed alpha
    assert f"| {fixed} | eval | CFE | fixed start, α 0.5 | 2 |" in text


def test_no_paired_ratio_without_shared_episodes(tmp_path):
    a = eval_run(tmp_path / "a", "camera-frontier", [{"world": "u", "area": 10.0}], seed=1)
    b = eval_run(tmp_path / "b", "map-frontier", [{"world": "u", "area": 10.0}], seed=2)
    write_report([a, b], tmp_path / "R.md")
    text = (tmp_path / "R.md").read_text()
    assert "No two of the evaluation runs ran the same episodes" in text and "| run A |" not in text
