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
    # the paper's figures beside ours: CFE at LiDAR 100 m has A/T (100 + 60) / 2 / 50 s = 1.60 m^2/s
    assert "| **CFE, paper** | Fig. 7, Urban Circuit Practice 03" in text and "| 2.38 | 3.34 |" in text
    assert "| CFE, ours | u | 1.60 [1.20, 2.00] | 2.00 | 1.60 [1.20, 2.00] | 2 |" in text
    assert "our runs of the Fig. 7 setting (LiDAR 100 m)" in text
    # CFE searches half of what the oracle does: oracle fraction 0.50 (paired: the same starts)
    assert "| 0.50 [0.50, 0.50] |" in text
    # sensitivity: CFE twice MFE at both ranges
    assert "| **all worlds** |" not in text  # one world: no pooled row beyond its kind
    assert "2.00 [2.00, 2.00] (1.60 / 0.80)" in text
    assert "exceeds the physical bound of 6.16 m²/s" in text
    # the training run's average beside the paper's DRL: 100 m^2 / 50 s = 2 m^2/s
    assert f"| DRL (PPO), ours (training) | {tmp_path / 'train'}: last 3 episodes, u | 2.00 [2.00, 2.00] | 2.00 |" in text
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
