"""Figures and reports are written whole or not at all: a failure after some files
were drawn leaves the user's files as they were and no file of its own."""

import json

import pytest

from tests.analysis.helpers import eval_run, three_episodes
from toolkit.analysis import compare as compare_mod
from toolkit.analysis import fig7 as fig7_mod
from toolkit.analysis.fig7 import plot_fig7
from toolkit.analysis.report import write_report
from toolkit.errors import AutosearchError


def snapshot(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def test_failing_report_force_keeps_the_old_report_and_its_figures(tmp_path, monkeypatch):
    cfe = eval_run(tmp_path / "cfe", "camera-frontier", three_episodes())
    mfe = eval_run(tmp_path / "mfe", "map-frontier", three_episodes())
    out = tmp_path / "rep" / "R.md"
    out.parent.mkdir()
    write_report([cfe, mfe], out)
    before = snapshot(out.parent)
    assert {"R.md", "R_fig7.png", "R_fig7.pdf", "R_fig7.json", "R_compare0.png"} <= set(before)

    # Fig. 7 is drawn first; the head-to-head figure after it fails
    def boom(data):
        raise AutosearchError("the head-to-head figure failed")

    # of other runs (other numbers): a Fig. 7 rewritten before the failure would differ from the old one
    cfe2 = eval_run(tmp_path / "cfe2", "camera-frontier", [{**e, "area": 2 * e["area"]} for e in three_episodes()])
    monkeypatch.setattr(compare_mod, "draw_compare", boom)
    with pytest.raises(AutosearchError, match="head-to-head figure failed"):
        write_report([cfe2, mfe], out, force=True)
    assert snapshot(out.parent) == before  # the same files, byte for byte: no new Fig. 7, no temporaries


def test_failing_plot_leaves_no_png_or_pdf(tmp_path, monkeypatch):
    cfe = eval_run(tmp_path / "cfe", "camera-frontier", three_episodes())
    out = tmp_path / "f" / "fig7.png"
    out.parent.mkdir()
    # the sidecar is written last: a NaN in it (JSON has none) used to leave the PNG and PDF behind
    real = fig7_mod.sidecar
    monkeypatch.setattr(fig7_mod, "sidecar", lambda *a: {**real(*a), "bad": float("nan")})
    with pytest.raises(ValueError, match="not JSON compliant"):
        plot_fig7([cfe], out)
    assert list(out.parent.iterdir()) == []
    # and with --force over an earlier figure, the earlier figure stays whole
    monkeypatch.setattr(fig7_mod, "sidecar", real)
    plot_fig7([cfe], out)
    before = snapshot(out.parent)
    other = eval_run(tmp_path / "other", "camera-frontier", [{"area": 10.0, "alpha": 0.9}])  # another figure
    monkeypatch.setattr(fig7_mod, "sidecar", lambda *a: {**real(*a), "bad": float("nan")})
    with pytest.raises(ValueError):
        plot_fig7([other], out, force=True)
    assert snapshot(out.parent) == before and json.loads((out.parent / "fig7.json").read_text())["figure"] == "fig7"
