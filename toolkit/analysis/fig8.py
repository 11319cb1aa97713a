"""Fig. 8 of the paper: average search speed against training episodes, per world (or
curriculum level) and over all worlds; several training runs overlay (e.g. warm start against scratch), with
the frontier methods' means on the same worlds as references.

Each curve is a trailing window over the run's finished episodes (of that world, in
finish order): the mean (thick) and the maximum (thin) of the last ``window`` episodes,
fewer at the start.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.ndimage import maximum_filter1d

from toolkit.analysis.comparable import differences
from toolkit.analysis.fig7 import check_metric
from toolkit.analysis.figures import check_figure_out, colour, draw_notes, json_floats, new_figure, save_figure
from toolkit.analysis.metrics import bound_speed, budget_s, episode_metrics
from toolkit.analysis.paper import PAPER
from toolkit.analysis.runs import AnalysisRun, load_runs, run_provenance, short
from toolkit.analysis.worldsets import ALL, AUTO_WORLDS
from toolkit.errors import AutosearchError

#: Colours of training runs (apart from the methods' colours of the references).
PAPER_BUDGET_S = 500.0  # the paper's 1000 steps of 0.5 s
RUN_COLOURS = ("tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:cyan", "k")


def rolling_mean(x, window: int) -> np.ndarray:
    """Mean of x[max(0, i - window + 1) .. i] for every i (float64 (n,)); a window
    longer than x is x's length (the same means)."""
    x = np.asarray(x, np.float64)
    window = min(window, max(x.size, 1))
    c = np.concatenate([[0.0], np.cumsum(x)])
    i = np.arange(1, x.size + 1)
    lo = np.maximum(0, i - window)
    return (c[i] - c[lo]) / (i - lo)


def rolling_max(x, window: int) -> np.ndarray:
    """Max of x[max(0, i - window + 1) .. i] for every i (float64 (n,)); a window
    longer than x is x's length (the same maxima)."""
    x = np.asarray(x, np.float64)
    if x.size == 0:
        return x
    window = min(window, x.size)
    # A centred filter shifted by origin to end at i; 'nearest' pads with x[0], which
    # lies in every window that the padding reaches, so the start is exact.
    return maximum_filter1d(x, size=window, origin=(window - 1) // 2, mode="nearest") if window > 1 else x.copy()


def check_window(window: int) -> None:
    if window < 1:
        raise AutosearchError(f"--window must be at least 1, got {window}")


#: Panels: one per world, one per curriculum level, or only all worlds; "auto" is
#: per world up to ``worldsets.AUTO_WORLDS`` worlds, else per level (a curriculum over dozens of
#: worlds would need dozens of panels).
PANELS = ("auto", "world", "level", "all")


def fig8_data(runs: Sequence[AnalysisRun], references: Sequence[AnalysisRun] = (), window: int = 1000,
              metric: str = "speed", panels: str = "auto") -> dict[str, Any]:
    """Per training run: per panel (world or curriculum level) and over all, episode
    numbers and the rolling mean and max of the metric; per reference method and panel:
    the mean of its per-world means over the worlds trained on in that panel."""
    attr, _ = check_metric(metric)
    check_window(window)
    if panels not in PANELS:
        raise AutosearchError(f"--panels {panels!r} is not one of {', '.join(PANELS)}")
    notes = differences([*runs, *references])
    longest = max(len(r.run) for r in runs)
    if window > longest:  # the same curves: name the window they are of
        notes.append(f"the window of {window:,} episodes is longer than the longest run: it is cut to that run's "
                     f"{longest:,} episodes, which draws the same curves")
        window = longest
    loaded = []
    for r in runs:
        m = episode_metrics(r.run.columns, r.sim, "train")
        order = np.argsort(m.episode, kind="stable")  # finish order
        loaded.append((r, m.select(order), np.asarray(r.run.columns["level"])[order]))
    worlds = list(dict.fromkeys(w for _, m, _ in loaded for w in m.world.tolist()))
    by = panels if panels != "auto" else ("world" if len(worlds) <= AUTO_WORLDS else "level")
    series: dict[str, dict[str, dict[str, np.ndarray]]] = {}
    panel_worlds: dict[str, set[str]] = {ALL: set(worlds)}
    for r, m, level in loaded:
        value = getattr(m, attr)
        keys = m.world if by == "world" else (np.array([f"level {k}" for k in level]) if by == "level"
                                               else np.full(len(m), ALL))
        per = {ALL: {"episode": m.episode, "mean": rolling_mean(value, window), "max": rolling_max(value, window)}}
        if by != "all":
            for key in sorted(dict.fromkeys(keys.tolist()), key=_order):
                sel = keys == key
                per[key] = {"episode": m.episode[sel], "mean": rolling_mean(value[sel], window),
                            "max": rolling_max(value[sel], window)}
                panel_worlds.setdefault(key, set()).update(m.world[sel].tolist())
        # A folder made by tools/demo_train_run.py says so in every legend.
        series[r.label + (" (synthetic)" if r.run.manifest.get("synthetic") else "")] = per
    panel_list = sorted((k for k in panel_worlds if k != ALL), key=_order)
    refs: dict[str, dict[str, Any]] = {}
    for ref in references:
        m = episode_metrics(ref.run.columns, ref.sim, "eval")
        value = getattr(m, attr)
        shared = [w for w in worlds if w in set(m.world.tolist())]
        if not shared:
            raise AutosearchError(f"reference run {ref.label!r} has none of the training worlds "
                                  f"({_some(worlds)}): give an evaluation on those worlds")
        d = refs.setdefault(short(ref.method), {"method": ref.method, "world": {}, "panel": {}, "coverage": {}})
        for w in shared:
            d["world"][w] = float(value[m.world == w].mean())
    for d in refs.values():
        for key, ws in panel_worlds.items():
            have = [w for w in worlds if w in ws and w in d["world"]]
            if have:
                d["panel"][key] = float(np.mean([d["world"][w] for w in have]))
                d["coverage"][key] = (len(have), len(ws))
    bounds = {round(float(bound_speed(r.sim["camera_range"], r.sim["v_max"], budget_s(r.sim))), 6) for r in runs}
    budgets = {budget_s(r.sim) for r in runs}
    return {"budget": budgets.pop() if len(budgets) == 1 else None, "series": series, "worlds": worlds,
            "panels": panel_list, "by": by, "references": refs, "window": window, "metric": metric,
            "bound": bounds.pop() if len(bounds) == 1 else None, "notes": notes}


def _order(key: str):
    """Levels in numeric order, worlds as they come."""
    return (0, int(key.split()[1]), "") if key.startswith("level ") else (1, 0, key)


def _some(names: list[str], k: int = 6) -> str:
    return ", ".join(names[:k]) + (f" and {len(names) - k} more" if len(names) > k else "")


def draw_fig8(data: dict[str, Any]):
    _, ylabel = check_metric(data["metric"])
    panels = [ALL] + data["panels"]
    cols = 1 if len(panels) == 1 else 2
    rows = math.ceil(len(panels) / cols)
    fig = new_figure(max(5.2 * cols, 8.0), 3.3 * rows + (0.8 if cols == 1 else 0))  # room for title and legend
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, panel in zip(axes, panels):
        for k, (label, per) in enumerate(data["series"].items()):
            if panel not in per:
                continue
            s, c = per[panel], RUN_COLOURS[k % len(RUN_COLOURS)]
            ax.plot(s["episode"], s["mean"], color=c, lw=1.6, label=f"{label}: mean of {data['window']}")
            ax.plot(s["episode"], s["max"], color=c, lw=0.7, alpha=0.6, label=f"{label}: max of {data['window']}")
        for name, ref in data["references"].items():
            if panel in ref["panel"]:
                have, of = ref["coverage"][panel]
                part = f" ({have} of {of} worlds)" if have < of else ""
                ax.axhline(ref["panel"][panel], color=colour(ref["method"]), ls="--", lw=1.1,
                           label=f"{name} eval mean{part}" if panel == ALL else None)
        # The paper's number is of 500 s episodes: beside runs of another budget it misleads.
        if panel == ALL and data["metric"] == "speed" and data["budget"] == PAPER_BUDGET_S:
            ax.axhline(PAPER["ppo"][0], color="k", ls="-.", lw=1, label=f"paper DRL, last 50k: {PAPER['ppo'][0]}")
        if data["bound"] is not None:
            ax.axhline(data["bound"], color="k", ls=":", lw=1, label=f"physical bound over the budget: {data['bound']:.2f}")
        ax.set_title(panel if panel == ALL or data["by"] == "world" else f"curriculum {panel}", fontsize=9)
        ax.set_xlabel("training episodes (finished)")
        ax.set_ylabel(ylabel, fontsize=8)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    handles, labels = axes[0].get_legend_handles_labels()
    # as many legend columns as the longest label leaves room for (labels are the paths given)
    entry_pt = 3.9 * max(map(len, labels), default=1) + 30  # about 3.9 pt a character at size 7
    ncols = max(1, min(3, len(labels), int(fig.get_figwidth() * 72 // entry_pt)))
    fig.legend(handles, labels, fontsize=7, loc="outside lower center", ncols=ncols)
    fig.suptitle(f"Fig. 8: {ylabel.split(' (')[0]} during training (trailing window of {data['window']} episodes)",
                 fontsize=10)
    draw_notes(fig, data["notes"])
    return fig


def plot_fig8(paths: Sequence[str | os.PathLike], out: str | os.PathLike, window: int = 1000,
              references: Sequence[str | os.PathLike] = (), metric: str = "speed", force: bool = False,
              panels: str = "auto") -> dict:
    """``autosearch plot fig8``: check the outputs, read the runs, draw, write."""
    check_metric(metric)
    check_window(window)
    if panels not in PANELS:
        raise AutosearchError(f"--panels {panels!r} is not one of {', '.join(PANELS)}")
    check_figure_out(out, force, inputs=[*paths, *references])
    runs = load_runs(paths, "train", "plot fig8")
    refs = [load_runs([p], "eval", "plot fig8 --reference")[0] for p in references]
    data = fig8_data(runs, refs, window, metric, panels)
    save_figure(draw_fig8(data), out, sidecar(data, runs, refs))
    return data


def sidecar(data: dict[str, Any], runs: Sequence[AnalysisRun], refs: Sequence[AnalysisRun]) -> dict[str, Any]:
    last = {label: {w: {"episodes": int(s["episode"].size), "last_mean": json_floats(s["mean"][-1:])[0]}
                    for w, s in per.items()} for label, per in data["series"].items()}
    return {"figure": "fig8", "metric": data["metric"], "window": data["window"],
            "inputs": [run_provenance(r) for r in runs], "references": [run_provenance(r) for r in refs],
            "panels": data["by"], "notes": data["notes"],
            "reference_means": {k: v["panel"] for k, v in data["references"].items()},
            "final": last, "paper_drl_mean": PAPER["ppo"][0]}
