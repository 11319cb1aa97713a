"""The head-to-head comparison: per world, the distribution of the search rate of every
method (box plots) and the searched area against time (median and interquartile band of
``curves.h5`` ``searched_m2``) under the physical bound π r² + 2 r v t.

Curves hold NaN after an episode's end; here an episode that ended early keeps its last
area to the end of the budget, as the search rate counts it.
"""

from __future__ import annotations

import inspect
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from toolkit.analysis.figures import check_figure_out, colour, new_figure, save_figure
from toolkit.analysis.metrics import bound_m2
from toolkit.analysis.runs import AnalysisRun, load_runs, run_provenance
from toolkit.analysis.tables import Group, groups
from toolkit.errors import AutosearchError


# Horizontal boxes: 'orientation' since matplotlib 3.10, 'vert' (deprecated there) before.
_HORIZONTAL = ({"orientation": "horizontal"} if "orientation" in inspect.signature(Axes.boxplot).parameters
               else {"vert": False})


def hold_last(curves: np.ndarray) -> np.ndarray:
    """float (E, T + 1) with each row's NaN tail replaced by its last finite value."""
    c = np.array(curves, np.float64)
    finite = np.isfinite(c)
    idx = np.where(finite, np.arange(c.shape[1]), 0)
    np.maximum.accumulate(idx, axis=1, out=idx)
    out = c[np.arange(c.shape[0])[:, None], idx]
    out[~finite.any(axis=1)] = np.nan
    return out


def curve_groups(runs: Sequence[AnalysisRun]) -> list[tuple[Group, np.ndarray, float]]:
    """(group, its curves float (E, T + 1) with held last values, dt) per group."""
    gs = groups(runs)
    out = []
    for g in gs:
        parts, dt = [], None
        for r in runs:
            if r.label not in g.runs:
                continue
            if "searched_m2" not in r.run.curves:
                raise AutosearchError(f"{r.label!r} has no curves.h5 with searched_m2: plot compare needs the "
                                      "area-vs-time curves 'autosearch eval' writes")
            parts.append(hold_last(r.run.curves["searched_m2"][r.run.columns["world"] == g.world]))
            dt = r.run.dt
        width = max(p.shape[1] for p in parts)
        curves = np.concatenate([np.pad(p, ((0, 0), (0, width - p.shape[1])), mode="edge") for p in parts])
        out.append((g, curves, float(dt)))
    return out


def compare_data(runs: Sequence[AnalysisRun]) -> dict[str, Any]:
    """Per world: per group, the search rates and the median and quartiles of the area."""
    data: dict[str, list[dict[str, Any]]] = {}
    for g, curves, dt in curve_groups(runs):
        t = np.arange(curves.shape[1]) * dt
        q25, q50, q75 = np.nanquantile(curves, [0.25, 0.5, 0.75], axis=0)
        data.setdefault(g.world, []).append({
            "group": g, "rate": g.metrics.rate, "t": t, "median": q50, "q25": q25, "q75": q75,
            "bound": bound_m2(g.sim["camera_range"], g.sim["v_max"], t)})
    return data


def draw_compare(data: dict[str, list[dict[str, Any]]]):
    worlds = list(data)
    fig = new_figure(11.0, 2.7 * len(worlds) + 0.4)
    axes = fig.subplots(len(worlds), 2, squeeze=False, width_ratios=[1, 1.4])
    for (box, curve), world in zip(axes, worlds):
        items = data[world]
        bp = box.boxplot([d["rate"] for d in items], widths=0.6, patch_artist=True, showmeans=True,
                         meanprops={"marker": "D", "markersize": 4, "markerfacecolor": "w"},
                         medianprops={"color": "k"}, **_HORIZONTAL)
        box.set_yticks(range(1, len(items) + 1), [d["group"].name for d in items])
        for patch, d in zip(bp["boxes"], items):
            patch.set_facecolor(colour(d["group"].method))
            patch.set_alpha(0.5)
        box.invert_yaxis()
        box.tick_params(axis="y", labelsize=7)
        box.set_xlabel("search rate A(T_end)/T_budget (m²/s)", fontsize=8)
        box.set_title(f"{world}: search rate (box: quartiles, diamond: mean)", fontsize=8)
        box.grid(alpha=0.3, axis="x")
        drawn_bound = set()
        for k, d in enumerate(items):
            c = colour(d["group"].method, k)
            curve.fill_between(d["t"], d["q25"], d["q75"], color=c, alpha=0.2, lw=0)
            curve.plot(d["t"], d["median"], color=c, lw=1.4, label=f"{d['group'].name} (n = {len(d['rate'])})")
            key = (d["t"][-1], d["bound"][-1])
            if key not in drawn_bound:
                drawn_bound.add(key)
                curve.plot(d["t"], d["bound"], color="k", ls=":", lw=1,
                           label="physical bound π r² + 2 r v t" if len(drawn_bound) == 1 else None)
        top = max(np.nanmax(d["q75"]) for d in items)
        curve.set_ylim(0, 1.15 * top)  # the bound grows far above the methods: keep them legible
        curve.set_xlabel("time (s)", fontsize=8)
        curve.set_ylabel("searched area (m²)", fontsize=8)
        curve.set_title(f"{world}: searched area, median and interquartile band", fontsize=8)
        curve.legend(fontsize=6, loc="upper left")
        curve.grid(alpha=0.3)
    return fig


def plot_compare(paths: Sequence[str | os.PathLike], out: str | os.PathLike, force: bool = False) -> dict[str, Any]:
    """``autosearch plot compare``: check the outputs, read the runs, draw, write."""
    check_figure_out(out, force, inputs=paths)
    runs = load_runs(paths, "eval", "plot compare")
    data = compare_data(runs)
    save_figure(draw_compare(data), out, sidecar(data, runs))
    return data


def sidecar(data: dict[str, list[dict[str, Any]]], runs: Sequence[AnalysisRun]) -> dict[str, Any]:
    return {"figure": "compare", "metric": "search rate A(T_end)/T_budget; area median and quartiles",
            "inputs": [run_provenance(r) for r in runs],
            "worlds": {w: [{"name": d["group"].name, "runs": d["group"].runs, "episodes": int(len(d["rate"])),
                            "rate_mean": float(np.mean(d["rate"])), "rate_median": float(np.median(d["rate"])),
                            "final_area_median": float(d["median"][-1])} for d in items]
                       for w, items in data.items()}}
