"""autosearch reproduce: refusals (fast) and the whole smoke study (slow)."""

import json

import pytest
from typer.testing import CliRunner

from cli import app
from tests.test_cli_worlds import one_line_error
from toolkit.reproduce import BUDGETS
from toolkit.rundir import read_run

runner = CliRunner()


def test_bad_budget_and_foreign_folder(tmp_path):
    one_line_error(runner.invoke(app, ["reproduce", "--budget", "huge", "--out", str(tmp_path / "r")]),
                   "--budget 'huge': use one of smoke, paper")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    one_line_error(runner.invoke(app, ["reproduce", "--out", str(mine)]), "is not a reproduction folder")
    assert sorted(p.name for p in mine.iterdir()) == ["thesis.tex"]
    (tmp_path / "afile").write_text("x")
    one_line_error(runner.invoke(app, ["reproduce", "--out", str(tmp_path / "afile" / "where")]), "is a file, not a folder")
    assert set(BUDGETS) == {"smoke", "paper"}


@pytest.mark.slow
def test_smoke_study_end_to_end_and_continue(shared_dir, tmp_path):
    out = tmp_path / "study"
    r = runner.invoke(app, ["reproduce", "--budget", "smoke", "--out", str(out), "--subt-dir",
                            str(shared_dir / "subt"), "--threads", "1", "--torch-threads", "1"])
    assert r.exit_code == 0, r.output
    record = json.loads((out / "reproduce.json").read_text())
    assert record["budget"] == "smoke" and "held-out evaluations" in record["steps"]
    assert (out / "report" / "REPORT.md").exists() and (out / "fig8.png").exists()
    # Fig. 8's frontier references ran on the worlds trained on (the train split)
    refs = json.loads((out / "fig8.json").read_text())["references"]
    assert [r["method"] for r in refs] == ["camera-frontier", "map-frontier"]
    assert all("_train_" in w for w in read_run(out / "eval" / "train_cfe").columns["world"])
    assert read_run(out / "train_warm").manifest["status"] == "finished"
    bc = read_run(out / "eval" / "test_bc_only")
    assert bc.manifest["label"] == "BC only" and len(bc) == 18
    assert read_run(out / "train_frontier").manifest["status"] == "finished"
    selector = read_run(out / "eval" / "test_ppo_frontier")
    assert len(selector) == 18 and ((selector.columns["agreement"] >= 0) & (selector.columns["agreement"] <= 1)).all()
    assert "learned frontier selector" in (out / "report" / "REPORT.md").read_text()
    before = (out / "eval" / "test_cfe" / "episodes.csv").read_text()
    r = runner.invoke(app, ["reproduce", "--budget", "smoke", "--out", str(out), "--subt-dir",
                            str(shared_dir / "subt"), "--threads", "1", "--torch-threads", "1"])
    assert r.exit_code == 0, r.output  # finished steps are kept
    assert (out / "eval" / "test_cfe" / "episodes.csv").read_text() == before
    assert json.loads((out / "reproduce.json").read_text())["wall_s"] < record["wall_s"]


def test_one_thread_each_by_default(tmp_path, monkeypatch):
    # with the libraries' defaults (2 threads each) the smoke study ran 8 times longer
    # beside another job on a 2-core machine
    import toolkit.reproduce
    import toolkit.threads

    seen = {}
    monkeypatch.setattr(toolkit.threads, "set_threads", lambda n, t: seen.update(numba=n, torch=t))
    monkeypatch.setattr(toolkit.reproduce, "reproduce", lambda *a, **k: {"wall_s": 0.0})
    r = runner.invoke(app, ["reproduce", "--out", str(tmp_path / "study")])
    assert r.exit_code == 0, r.output
    assert seen == {"numba": 1, "torch": 1}
