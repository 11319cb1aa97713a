"""Fig. 7 of the paper: search speed against alpha for Camera (CFE) and Map (MFE)
Frontier Exploration: every episode a point, means of alpha bins with bootstrap
intervals, the paper's means as dashed references where the runs are comparable with
them (all on the paper's world under its protocol), the physical bound dotted."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from toolkit.analysis.bootstrap import mean_interval
from toolkit.analysis.comparable import differences
from toolkit.analysis.figures import check_figure_out, colour, draw_notes, json_floats, new_figure, save_figure
from toolkit.analysis.metrics import bound_speed, budget_s, episode_metrics
from toolkit.analysis.paper import PAPER, PAPER_WORLD, protocol_differences
from toolkit.analysis.runs import AnalysisRun, load_runs, run_provenance, short
from toolkit.errors import AutosearchError

METHODS = ("camera-frontier", "map-frontier")
#: Metric choices of the frontier figures: attribute of EpisodeMetrics and axis label.
METRICS = {"speed": ("speed", "search speed A/T (m²/s)"),
           "rate": ("rate", "search rate A/T_budget (m²/s)")}


def check_metric(metric: str) -> tuple[str, str]:
    if metric not in METRICS:
        raise AutosearchError(f"--metric {metric!r} is not one of {', '.join(METRICS)}")
    return METRICS[metric]


#: The most alpha bins: a bin of 0.001 already holds no episode of most runs.
MAX_BINS = 1000


def check_bins(bins: int) -> None:
    if not 1 <= bins <= MAX_BINS:
        raise AutosearchError(f"--bins must be 1 to {MAX_BINS} (equal bins of alpha over [0, 1]), got {bins}")


def fig7_data(runs: Sequence[AnalysisRun], bins: int = 10, metric: str = "speed") -> dict[str, Any]:
    """``{"methods": {method: ...}, "paper": bool, "notes": [sentence]}``: per method
    (runs pooled), alpha and metric per episode, and per alpha bin (equal bins over
    [0, 1]) episodes, mean and interval (NaN for bins of fewer than 2). ``paper``: the
    runs are comparable with the paper's Fig. 7 (all on its world, under its protocol),
    so its means are drawn beside ours; ``notes``: what differs among the runs."""
    attr, _ = check_metric(metric)
    check_bins(bins)
    edges = np.linspace(0.0, 1.0, bins + 1)
    out: dict[str, dict[str, Any]] = {}
    for method in METHODS:
        mine = [r for r in runs if r.method == method]
        if not mine:
            continue
        ms = [episode_metrics(r.run.columns, r.sim) for r in mine]
        alpha = np.concatenate([m.alpha for m in ms])
        value = np.concatenate([getattr(m, attr) for m in ms])
        if not np.all(np.isfinite(alpha)):
            raise AutosearchError(f"runs of {method} without an alpha per episode: {', '.join(r.label for r in mine)}")
        # floor(alpha * bins), not digitize on linspace edges: 0.3 belongs to [0.3, 0.4)
        which = np.clip(np.floor(alpha * bins + 1e-9).astype(int), 0, bins - 1)
        n, mean, lo, hi = [], [], [], []
        for b in range(bins):
            v = value[which == b]
            n.append(int(v.size))
            mean.append(float(v.mean()) if v.size else float("nan"))
            lo_b, hi_b = mean_interval(v) if v.size >= 2 else (float("nan"), float("nan"))
            lo.append(lo_b)
            hi.append(hi_b)
        out[method] = {"runs": [r.label for r in mine], "worlds": sorted({w for r in mine for w in r.worlds}),
                       "alpha": alpha, "value": value, "edges": edges, "n": np.array(n), "mean": np.array(mean),
                       "lo": np.array(lo), "hi": np.array(hi), "overall_mean": float(value.mean()),
                       "overall_max": float(value.max()),
                       "bound": float(np.mean([bound_speed(r.sim["camera_range"], r.sim["v_max"], budget_s(r.sim))
                                               for r in mine]))}
    paper = all(r.worlds == [PAPER_WORLD] and not protocol_differences(r.sim) for r in runs)
    notes = differences(runs)
    if not paper and metric == "speed":
        notes.append(f"the paper's means are not drawn: its Fig. 7 is of {PAPER_WORLD} under its protocol, and these "
                     "runs are not")
    return {"methods": out, "paper": paper, "notes": notes}


def draw_fig7(data: dict[str, Any], metric: str = "speed"):
    _, ylabel = check_metric(metric)
    fig = new_figure(7.0, 4.4)
    ax = fig.add_subplot()
    for method, d in data["methods"].items():
        c = colour(method)
        ax.scatter(d["alpha"], d["value"], s=9, alpha=0.35, color=c, linewidths=0)
        centres = (d["edges"][:-1] + d["edges"][1:]) / 2
        ok = d["n"] > 0
        yerr = np.abs(np.vstack([d["mean"] - d["lo"], d["hi"] - d["mean"]]))
        ax.errorbar(centres[ok], d["mean"][ok], yerr=np.nan_to_num(yerr[:, ok]), color=c, marker="o", ms=4,
                    capsize=3, lw=1.5, label=f"{short(method)} ours: mean {d['overall_mean']:.2f}, "
                                             f"n = {len(d['value'])} (bins: mean, 95 % CI)")
        if metric == "speed" and data["paper"]:
            ax.axhline(PAPER[method][0], color=c, ls="--", lw=1.2,
                       label=f"{short(method)} paper: mean {PAPER[method][0]:.2f}")
    bounds = {round(d["bound"], 3) for d in data["methods"].values()}
    if len(bounds) == 1:
        b = bounds.pop()
        ax.axhline(b, color="k", ls=":", lw=1, label=f"physical bound over the budget: {b:.2f}")
    worlds = sorted({w for d in data["methods"].values() for w in d["worlds"]})
    ax.set_xlabel("alpha (weight of path cost; 1 - alpha on utility)")
    ax.set_ylabel(ylabel)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(bottom=0)
    where = ", ".join(worlds) if len(worlds) <= 2 else f"{len(worlds)} worlds pooled"
    ax.set_title(f"Fig. 7: {ylabel.split(' (')[0]} vs alpha  ·  {where}", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    draw_notes(fig, data["notes"])
    return fig


def plot_fig7(paths: Sequence[str | os.PathLike], out: str | os.PathLike, bins: int = 10, metric: str = "speed",
              force: bool = False) -> dict[str, Any]:
    """``autosearch plot fig7``: check the outputs, read the runs, draw, write."""
    check_metric(metric)
    check_bins(bins)
    check_figure_out(out, force, inputs=paths)
    runs = load_runs(paths, "eval", "plot fig7", methods=METHODS)
    data = fig7_data(runs, bins, metric)
    save_figure(draw_fig7(data, metric), out, sidecar(data, runs, metric))
    return data


def sidecar(data: dict[str, Any], runs: Sequence[AnalysisRun], metric: str) -> dict[str, Any]:
    methods = data["methods"]
    return {
        "figure": "fig7", "metric": metric, "inputs": [run_provenance(r) for r in runs], "notes": data["notes"],
        "paper_mean": {m: PAPER[m][0] for m in methods} if data["paper"] else None,
        "bins": {m: {"edges": d["edges"].tolist(), "n": d["n"].tolist(), "mean": json_floats(d["mean"]),
                     "lo": json_floats(d["lo"]), "hi": json_floats(d["hi"])} for m, d in methods.items()},
        "mean": {m: d["overall_mean"] for m, d in methods.items()},
        "max": {m: d["overall_max"] for m, d in methods.items()},
    }
