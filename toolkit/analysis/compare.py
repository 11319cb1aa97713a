"""The head-to-head comparison: per world, or pooled per world kind and over all worlds
(the default beyond ``worldsets.AUTO_WORLDS`` worlds), the distribution of the search
rate of every method (box plots) and the searched area against time (median and
interquartile band of ``curves.h5`` ``searched_m2``) under the physical bound
π r² + 2 r v t.

Curves hold NaN after an episode's end; here an episode that ended early keeps its last
area to the end of the budget, as the search rate counts it.
"""

from __future__ import annotations

import dataclasses
import inspect
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from toolkit.analysis.comparable import differences
from toolkit.analysis.figures import check_figure_out, colour, draw_notes, new_figure, save_figure
from toolkit.analysis.metrics import bound_m2
from toolkit.analysis.runs import AnalysisRun, load_runs, run_provenance
from toolkit.analysis.tables import Group, concat, groups, sim_key
from toolkit.analysis.worldsets import AUTO_WORLDS, pooled_sets, set_label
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


#: Panels: one per world, or pooled (per world kind and over all worlds); "auto" is per
#: world up to ``worldsets.AUTO_WORLDS`` worlds, else pooled.
VIEWS = ("auto", "world", "pooled")


def compare_data(runs: Sequence[AnalysisRun], view: str = "auto") -> dict[str, Any]:
    """The figure's panels: ``{"view": "world" | "pooled", "panels": {name: [item]},
    "notes": [sentence]}``, an item per group of the panel with its search rates and the
    median and quartiles of its area against time.

    A pooled panel pools each method and setting over the panel's worlds, and is drawn
    only where every group in it ran the same worlds (else it would set one method's
    worlds beside another's): such a panel is left out with a note; when none is left,
    "pooled" is refused and "auto" draws a panel per world.
    """
    if view not in VIEWS:
        raise AutosearchError(f"--view {view!r} is not one of {', '.join(VIEWS)}")
    per_world = curve_groups(runs)
    worlds = list(dict.fromkeys(g.world for g, _, _ in per_world))
    notes = differences(runs)
    if view == "world" or (view == "auto" and len(worlds) <= AUTO_WORLDS):
        return {"view": "world", "panels": _per_world(per_world), "notes": notes}
    panels: dict[str, list[dict[str, Any]]] = {}
    mixed = []
    for name, ws in pooled_sets(worlds, {g.world: g.kind for g, _, _ in per_world}):
        keyed: dict[tuple, list] = {}
        for g, curves, dt in per_world:
            if g.world in ws:
                keyed.setdefault((g.method, sim_key(g.sim), g.alpha), []).append((g, curves, dt))
        covered = {frozenset(g.world for g, _, _ in parts) for parts in keyed.values()}
        if len(covered) > 1:
            mixed.append(name)
            continue
        label = set_label(name, len(next(iter(covered))))
        panels[label] = [_item(*_pool(parts, name)) for parts in keyed.values()]
    what = " and ".join(mixed)
    if not panels and view == "auto":
        notes.append(f"one panel per world: the runs ran on different worlds, and pooling them over {what} would set "
                     "one method's worlds beside another's")
        return {"view": "world", "panels": _per_world(per_world), "notes": notes}
    if not panels:
        raise AutosearchError(f"the runs ran on different worlds, so pooling them over {what} would set one "
                              "method's worlds beside another's: give runs of one world set, or --view world")
    if mixed:
        notes.append(f"no pooled panel of {what}: the runs ran on different worlds there ('plot compare --view "
                     "world' shows each world)")
    return {"view": "pooled", "panels": panels, "notes": notes}


def _per_world(per_world: list[tuple[Group, np.ndarray, float]]) -> dict[str, list[dict[str, Any]]]:
    panels: dict[str, list[dict[str, Any]]] = {}
    for g, curves, dt in per_world:
        panels.setdefault(g.world, []).append(_item(g, curves, dt))
    return panels


def _pool(parts: list[tuple[Group, np.ndarray, float]], name: str) -> tuple[Group, np.ndarray, float]:
    """One method and setting's groups on several worlds as one (its world: ``name``)."""
    g = parts[0][0]
    width = max(c.shape[1] for _, c, _ in parts)
    curves = np.concatenate([np.pad(c, ((0, 0), (0, width - c.shape[1])), mode="edge") for _, c, _ in parts])
    runs = list(dict.fromkeys(label for p, _, _ in parts for label in p.runs))
    pooled = dataclasses.replace(g, world=name, kind="", runs=runs, metrics=concat([p.metrics for p, _, _ in parts]))
    return pooled, curves, parts[0][2]


def _item(g: Group, curves: np.ndarray, dt: float) -> dict[str, Any]:
    t = np.arange(curves.shape[1]) * dt
    q25, q50, q75 = np.nanquantile(curves, [0.25, 0.5, 0.75], axis=0)
    return {"group": g, "rate": g.metrics.rate, "t": t, "median": q50, "q25": q25, "q75": q75,
            "worlds": list(dict.fromkeys(g.metrics.world.tolist())),
            "bound": bound_m2(g.sim["camera_range"], g.sim["v_max"], t)}


def draw_compare(data: dict[str, Any]):
    panels = data["panels"]
    fig = new_figure(11.0, 2.7 * len(panels) + 0.4)
    axes = fig.subplots(len(panels), 2, squeeze=False, width_ratios=[1, 1.4])
    for (box, curve), world in zip(axes, panels):
        items = panels[world]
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
    draw_notes(fig, data["notes"])
    return fig


def plot_compare(paths: Sequence[str | os.PathLike], out: str | os.PathLike, force: bool = False,
                 view: str = "auto") -> dict[str, Any]:
    """``autosearch plot compare``: check the outputs, read the runs, draw, write."""
    if view not in VIEWS:
        raise AutosearchError(f"--view {view!r} is not one of {', '.join(VIEWS)}")
    check_figure_out(out, force, inputs=paths)
    runs = load_runs(paths, "eval", "plot compare")
    data = compare_data(runs, view)
    save_figure(draw_compare(data), out, sidecar(data, runs))
    return data


def sidecar(data: dict[str, Any], runs: Sequence[AnalysisRun]) -> dict[str, Any]:
    return {"figure": "compare", "metric": "search rate A(T_end)/T_budget; area median and quartiles",
            "view": data["view"], "notes": data["notes"], "inputs": [run_provenance(r) for r in runs],
            "panels": {p: [{"name": d["group"].name, "runs": d["group"].runs, "worlds": d["worlds"],
                            "episodes": int(len(d["rate"])), "rate_mean": float(np.mean(d["rate"])),
                            "rate_median": float(np.median(d["rate"])),
                            "searched_mean": float(np.mean(d["group"].metrics.area)),
                            "final_area_median": float(d["median"][-1])} for d in items]
                       for p, items in data["panels"].items()}}
