"""When does the camera frontier beat the map frontier? The CFE/MFE ratio of mean
search rate against LiDAR range (and beam count), per world, per world kind and over
all worlds.

Input: evaluation runs of camera-frontier and map-frontier that share every simulator
setting but ``lidar_range`` and ``lidar_beams``. The ratio's interval is a paired bootstrap when both
methods ran the same episodes (one seed, ``--random-start``: episode j has the same world
and start for both), stratified by world when worlds are pooled (each world keeps its
episodes in every resample, so pooling never reweights worlds).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from toolkit.analysis.fig7 import check_metric
from toolkit.analysis.figures import check_figure_out, colour, new_figure, save_figure
from toolkit.analysis.metrics import Summary
from toolkit.analysis.paper import PAPER
from toolkit.analysis.runs import AnalysisRun, load_runs, run_provenance
from toolkit.analysis.pairing import pair_episodes
from toolkit.analysis.tables import Group, concat, groups, paired_ratio, sim_key, varying_keys
from toolkit.analysis.worldsets import ALL
from toolkit.errors import AutosearchError

METHODS = ("camera-frontier", "map-frontier")
PAPER_RATIO = PAPER["camera-frontier"][0] / PAPER["map-frontier"][0]


#: The simulator fields the study varies; runs must agree on every other one.
VARIED = ("lidar_range", "lidar_beams")


def sensitivity_cells(runs: Sequence[AnalysisRun], metric: str = "rate") -> list[dict[str, Any]]:
    """One cell per LiDAR (range, beams) and world set (each world, each world kind, all
    worlds) where both methods ran: CFE and MFE ``Summary`` and the ratio of their means."""
    attr, _ = check_metric(metric)
    other = [k for k in varying_keys([r.sim for r in runs]) if k not in VARIED]
    if other:
        raise AutosearchError(f"the runs differ in {', '.join(other)} besides the LiDAR: give the CFE and MFE "
                              "runs of one setting")
    by: dict[tuple[tuple[float, int], str, str], Group] = {}
    for g in groups(runs):
        by[((float(g.sim["lidar_range"]), int(g.sim["lidar_beams"])), g.world, g.method)] = g
    cells = []
    for lidar in sorted({k[0] for k in by}, key=lambda x: (x[1], -x[0])):
        worlds = [w for (r, w, m) in by if r == lidar and m == METHODS[0] and (r, w, METHODS[1]) in by]
        kind = {w: by[(lidar, w, METHODS[0])].kind or "unknown kind" for w in worlds}
        sets = [(w, "world", [w]) for w in worlds]
        sets += [(k, "kind", [w for w in worlds if kind[w] == k]) for k in dict.fromkeys(kind.values())]
        if len(worlds) > 1:
            sets.append((ALL, "all", worlds))
        for name, level, ws in sets:
            cfe = concat([by[(lidar, w, METHODS[0])].metrics for w in ws])
            mfe = concat([by[(lidar, w, METHODS[1])].metrics for w in ws])
            a, b = getattr(cfe, attr), getattr(mfe, attr)
            cells.append({
                "lidar_range": lidar[0], "lidar_beams": lidar[1], "set": name, "level": level, "worlds": ws,
                "kind": kind[ws[0]] if level == "world" else name,
                "cfe": Summary.of(a, cfe.world), "mfe": Summary.of(b, mfe.world),
                "collided": (int(cfe.collided.sum()), int(mfe.collided.sum())),
                **paired_ratio(a, b, pair_episodes(cfe, mfe), cfe.world, mfe.world)})
    if not cells:
        raise AutosearchError("no world has both a camera-frontier and a map-frontier run with the same LiDAR")
    return cells


def draw_sensitivity(cells: list[dict[str, Any]], metric: str = "rate"):
    _, ylabel = check_metric(metric)
    sets = list(dict.fromkeys(c["set"] for c in cells if c["level"] in ("kind", "all")))
    beams = sorted({c["lidar_beams"] for c in cells})
    styles = dict(zip(beams, ("-", "--", ":", "-.")))
    markers = dict(zip(beams, ("o", "s", "^", "D")))

    def tag(b: int) -> str:
        return f", {b} beams" if len(beams) > 1 else ""

    # The ratio on the left, spanning the rows; the means per world set in two columns.
    rows = max(1, -(-len(sets) // 2))
    fig = new_figure(4.6 + 3.6 * min(2, len(sets)), 2.9 * rows + 0.4)
    grid = fig.add_gridspec(rows, 3 if len(sets) > 1 else 2, width_ratios=[1.3, 1, 1][: 3 if len(sets) > 1 else 2])
    ax = fig.add_subplot(grid[:, 0])
    axes = [ax] + [fig.add_subplot(grid[k // 2, 1 + k % 2]) for k in range(len(sets))]
    ranges = sorted({c["lidar_range"] for c in cells})
    for k, s in enumerate(sets):
        for b in beams:
            cs = sorted((c for c in cells if c["set"] == s and c["lidar_beams"] == b), key=lambda c: c["lidar_range"])
            if not cs:
                continue
            x = np.array([c["lidar_range"] for c in cs]) * (1 + 0.03 * (k - len(sets) / 2))  # side by side
            y = np.array([c["ratio"] for c in cs])
            err = np.abs(np.vstack([y - [c["lo"] for c in cs], [c["hi"] for c in cs] - y]))
            ax.errorbar(x, y, yerr=err, marker=markers[b], ms=4, capsize=3, lw=2.2 if s == ALL else 1.2,
                        ls=styles[b], color="k" if s == ALL else f"C{k}", label=s + tag(b))
    for c in cells:
        if c["level"] == "world":
            ax.plot(c["lidar_range"], c["ratio"], marker=markers[c["lidar_beams"]], ls="none", color="0.6", ms=3,
                    zorder=0)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axhline(PAPER_RATIO, color="k", ls="--", lw=1, label=f"paper (2.38 / 1.01 = {PAPER_RATIO:.2f})")
    ax.set_xscale("log")
    ax.set_xticks(ranges, [f"{r:g}" for r in ranges])
    ax.minorticks_off()
    ax.set_xlabel("LiDAR range (m)")
    ax.set_ylabel("CFE / MFE (ratio of means)")
    ax.set_title("CFE/MFE ratio, 95 % CI (grey: single worlds)", fontsize=8)
    ax.legend(fontsize=6)
    ax.grid(alpha=0.3)
    for ax, s in zip(axes[1:], sets):
        n_worlds = n = 0
        for b in beams:
            cs = sorted((c for c in cells if c["set"] == s and c["lidar_beams"] == b), key=lambda c: c["lidar_range"])
            if not cs:
                continue
            n_worlds, n = len(cs[0]["worlds"]), cs[0]["cfe"].n
            x = np.array([c["lidar_range"] for c in cs])
            for key, method, dx in (("cfe", "camera-frontier", 0.97), ("mfe", "map-frontier", 1.03)):
                y = np.array([c[key].mean for c in cs])
                err = np.abs(np.vstack([y - [c[key].lo for c in cs], [c[key].hi for c in cs] - y]))
                ax.errorbar(x * dx, y, yerr=err, marker=markers[b], ms=4, capsize=3, ls=styles[b],
                            color=colour(method), label=("CFE" if key == "cfe" else "MFE") + tag(b))
        ax.set_xscale("log")
        ax.set_xticks(ranges, [f"{r:g}" for r in ranges])
        ax.minorticks_off()
        ax.set_ylim(bottom=0)
        ax.set_xlabel("LiDAR range (m)")
        ax.set_ylabel(ylabel, fontsize=8)
        ax.set_title(f"{s} ({n_worlds} worlds, {n} episodes each method)", fontsize=8)
        ax.legend(fontsize=6)
        ax.grid(alpha=0.3)
    fig.suptitle("When does the camera frontier beat the map frontier?", fontsize=10)
    return fig


def plot_sensitivity(paths: Sequence[str | os.PathLike], out: str | os.PathLike, metric: str = "rate",
                     force: bool = False) -> list[dict[str, Any]]:
    """``autosearch plot sensitivity``: check the outputs, read the runs, draw, write."""
    check_metric(metric)
    check_figure_out(out, force, inputs=paths)
    runs = load_runs(paths, "eval", "plot sensitivity", methods=METHODS)
    cells = sensitivity_cells(runs, metric)
    save_figure(draw_sensitivity(cells, metric), out, sidecar(cells, runs, metric))
    return cells


def cell_json(c: dict[str, Any]) -> dict[str, Any]:
    s = {k: v for k, v in c.items() if k not in ("cfe", "mfe")}
    for key in ("cfe", "mfe"):
        s[key] = {f: getattr(c[key], f) for f in ("n", "mean", "max", "std", "lo", "hi")}
    return json.loads(json.dumps(s, default=float).replace("Infinity", "null").replace("NaN", "null"))


def sidecar(cells: list[dict[str, Any]], runs: Sequence[AnalysisRun], metric: str) -> dict[str, Any]:
    return {"figure": "sensitivity", "metric": metric, "inputs": [run_provenance(r) for r in runs],
            "paper_ratio": PAPER_RATIO, "cells": [cell_json(c) for c in cells],
            "setting": json.loads(sim_key(runs[0].sim, VARIED))}
