"""Artifacts found against time, the SubT Challenge's score beside the search speed:
per world, the median and interquartile band of ``curves.h5`` ``artifacts_found`` of
every method and setting, under the world's total.

As in the head-to-head figure (``compare``), an episode that ended early keeps what it
had found to the end of the budget. Worlds without artifacts are left out.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from toolkit.analysis.comparable import differences
from toolkit.analysis.compare import hold_last
from toolkit.analysis.figures import check_figure_out, colour, draw_notes, new_figure, save_figure
from toolkit.analysis.runs import AnalysisRun, load_runs, run_provenance
from toolkit.analysis.tables import groups
from toolkit.errors import AutosearchError

#: Times (s) at which the sidecar lists each group's median and mean found (those
#: inside the budget, and the budget's end).
REPORT_TIMES_S = (60.0, 120.0, 250.0, 500.0)


def artifact_data(runs: Sequence[AnalysisRun]) -> dict[str, Any]:
    """``{"worlds": {world: [item]}, "notes": [sentence]}``: per world with artifacts,
    per group, its curves' median and quartiles against time, the world's total and the
    counts found by the end; ``notes``: what differs among the runs."""
    for r in runs:
        if "artifacts_found" not in r.run.curves or "artifacts_total" not in r.run.columns:
            raise AutosearchError(f"{r.label!r} has no artifacts_found curves: it was written before artifacts were "
                                  "scored; rerun it with 'autosearch eval'")
    data: dict[str, list[dict[str, Any]]] = {}
    for g in groups(runs):
        total = int(np.nanmax(g.metrics.artifacts_total)) if len(g.metrics) else 0
        if total == 0:
            continue
        parts, dt = [], None
        for r in runs:
            if r.label in g.runs:
                parts.append(hold_last(r.run.curves["artifacts_found"][r.run.columns["world"] == g.world]))
                dt = r.run.dt
        width = max(p.shape[1] for p in parts)
        curves = np.concatenate([np.pad(p, ((0, 0), (0, width - p.shape[1])), mode="edge") for p in parts])
        t = np.arange(curves.shape[1]) * float(dt)
        q25, q50, q75 = np.nanquantile(curves, [0.25, 0.5, 0.75], axis=0)
        data.setdefault(g.world, []).append({"group": g, "t": t, "median": q50, "q25": q25, "q75": q75,
                                             "mean": np.nanmean(curves, axis=0), "total": total,
                                             "final": g.metrics.artifacts})
    if not data:
        raise AutosearchError("none of these runs' worlds has artifacts: plot artifacts needs worlds that carry "
                              "them (the shipped banks of this version do)")
    return {"worlds": data, "notes": differences(runs)}


def draw_artifacts(data: dict[str, Any]):
    notes, data = data["notes"], data["worlds"]
    worlds = list(data)
    cols = min(3, len(worlds))
    rows = -(-len(worlds) // cols)
    fig = new_figure(4.6 * cols, 3.3 * rows + 0.3)
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, world in zip(axes.flat, worlds):
        items = data[world]
        for k, d in enumerate(items):
            c = colour(d["group"].method, k)
            ax.fill_between(d["t"], d["q25"], d["q75"], color=c, alpha=0.2, lw=0, step="post")
            ax.step(d["t"], d["median"], where="post", color=c, lw=1.4,
                    label=f"{d['group'].name}: {np.mean(d['final']):.1f} (n = {len(d['final'])})")
        total = items[0]["total"]
        # the world's total can lie far above what a short budget finds: keep the methods legible
        top = max(max(float(np.nanmax(d["q75"])) for d in items), max(float(np.nanmax(d["mean"])) for d in items))
        top = min(total * 1.08, max(2.0, 1.3 * top))
        if total <= top:
            ax.axhline(total, color="k", ls=":", lw=1, label=f"all {total} artifacts")
        ax.set_ylim(0, top)
        ax.set_xlabel("time (s)", fontsize=8)
        ax.set_ylabel(f"artifacts found (of {total})", fontsize=8)
        ax.set_title(f"{world}: median and interquartile band", fontsize=8)
        ax.legend(fontsize=6, loc="upper left", title="mean found at the end", title_fontsize=6)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(worlds):]:
        ax.axis("off")
    draw_notes(fig, notes)
    return fig


def sidecar(data: dict[str, Any], runs: Sequence[AnalysisRun]) -> dict[str, Any]:
    def at(d: dict[str, Any], key: str) -> dict[str, float]:
        t = d["t"]
        return {f"{s:g}": float(d[key][int(np.argmin(np.abs(t - s)))])
                for s in sorted({*(s for s in REPORT_TIMES_S if s <= t[-1]), float(t[-1])})}

    return {"figure": "artifacts", "metric": "artifacts found (curves.h5 artifacts_found); median and quartiles",
            "inputs": [run_provenance(r) for r in runs], "notes": data["notes"],
            "worlds": {w: [{"name": d["group"].name, "runs": d["group"].runs, "episodes": int(len(d["final"])),
                            "total": d["total"], "final_mean": float(np.mean(d["final"])),
                            "final_median": float(np.median(d["final"])),
                            "median_at_s": at(d, "median"), "mean_at_s": at(d, "mean")} for d in items]
                       for w, items in data["worlds"].items()}}


def plot_artifacts(paths: Sequence[str | os.PathLike], out: str | os.PathLike, force: bool = False) -> dict[str, Any]:
    """``autosearch plot artifacts``: check the outputs, read the runs, draw, write."""
    check_figure_out(out, force, inputs=paths)
    runs = load_runs(paths, "eval", "plot artifacts")
    data = artifact_data(runs)
    save_figure(draw_artifacts(data), out, sidecar(data, runs))
    return data
