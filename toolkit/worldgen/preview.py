"""PNG previews of worlds: free space, walls, unreachable free space, start pose,
artifacts (a marker per type) and a scale bar in metres; one image per world and a
contact sheet of many."""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; no display on servers or CI
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from toolkit.rundir import atomic_path  # noqa: E402
from toolkit.errors import AutosearchError  # noqa: E402
from toolkit.worldgen.artifacts import ARTIFACT_TYPES, SHORT_NAMES  # noqa: E402
from toolkit.worldgen.world import World  # noqa: E402

# 0 wall, 1 free but unreachable, 2 reachable free.
_CMAP = ListedColormap(["#2b2b2b", "#b0b0b0", "#ffffff"])
# A marker and colour per artifact type (ARTIFACT_TYPES order), legible on white and
# apart from the red start marker.
_ARTIFACT_STYLE = dict(zip(ARTIFACT_TYPES, [("*", "#ffbf00"), ("s", "#9467bd"), ("D", "#2ca02c"), ("^", "#8c564b"),
                                            ("v", "#ff7f0e"), ("P", "#17becf"), ("X", "#e377c2")]))


def _scale_bar_length(width_m: float) -> float:
    """A round length (1, 2, 5 x 10^k m) near a fifth of the width."""
    target = width_m / 5
    base = 10 ** math.floor(math.log10(target))
    return max(m * base for m in (1, 2, 5) if m * base <= target)


def scale_bar(ax: plt.Axes, world: World) -> None:
    """A labelled bar of a round length in the lower right of a world drawn in metres."""
    x0, y0 = world.origin
    w, h = world.size_m
    bar = _scale_bar_length(w)
    bx, by = x0 + w * 0.96 - bar, y0 + h * 0.04  # lower right: starts sit near origins
    ax.plot([bx, bx + bar], [by, by], color="#1f77b4", linewidth=3, solid_capstyle="butt")
    ax.text(bx + bar / 2, by + h * 0.015, f"{bar:g} m", color="#1f77b4", ha="center", va="bottom", fontsize=8,
            bbox={"facecolor": "white", "edgecolor": "none", "pad": 1})


def draw_artifacts(ax: plt.Axes, world: World, size: float = 6.0, legend: bool = True) -> None:
    """A marker per artifact of ``world`` (shape and colour per type), with a legend."""
    for t in ARTIFACT_TYPES:
        xy = [(a.x, a.y) for a in world.artifacts if a.type == t]
        if xy:
            marker, col = _ARTIFACT_STYLE[t]
            x, y = zip(*xy)
            ax.plot(x, y, marker, color=col, markersize=size, markeredgecolor="k", markeredgewidth=0.4,
                    label=f"{SHORT_NAMES[t]} ({len(xy)})")
    if legend and world.artifacts:
        ax.legend(fontsize=6, loc="best", framealpha=0.85, title=f"{len(world.artifacts)} artifacts",
                  title_fontsize=6)


def draw_world(ax: plt.Axes, world: World, title: str | None = None, legend: bool = True) -> None:
    """Draw ``world`` on ``ax`` in world coordinates (metres)."""
    layer = np.where(world.grid == 0, 1, 0).astype(np.uint8)
    layer[world.reachable_free] = 2
    x0, y0 = world.origin
    w, h = world.size_m
    ax.imshow(layer, cmap=_CMAP, vmin=0, vmax=2, origin="lower", extent=(x0, x0 + w, y0, y0 + h), interpolation="nearest")
    sx, sy, yaw = world.start
    arrow = max(w, h) / 25
    ax.plot([sx], [sy], "o", color="#d62728", markersize=5)
    ax.arrow(sx, sy, arrow * math.cos(yaw), arrow * math.sin(yaw), color="#d62728", width=arrow / 8, length_includes_head=True)
    draw_artifacts(ax, world, 6.0 if legend else 3.5, legend)
    scale_bar(ax, world)
    ax.set_title(title or world.name, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])


def _save(fig: plt.Figure, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)


def safe_file_stem(name: str) -> str:
    """A file-name stem for a world name (other characters become '_')."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name) or "world"


def write_previews(worlds: Sequence[World], out_dir: str | os.PathLike, sheet: bool = True) -> list[Path]:
    """Write ``<name>.png`` per world, and ``contact_sheet.png`` when ``sheet`` and there
    is more than one world, into ``out_dir`` (created if missing). Returns the paths."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise AutosearchError(f"preview folder {str(out)!r} is a file: give a folder")
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for world in worlds:
        fig, ax = plt.subplots(figsize=(6, 6 * world.shape[0] / max(world.shape[1], 1) + 0.4))
        w, h = world.size_m
        draw_world(ax, world, f"{world.name}  ({w:.0f} x {h:.0f} m, reachable {world.reachable_area_m2:,.0f} m²)")
        path = out / f"{safe_file_stem(world.name)}.png"
        _save(fig, path)
        paths.append(path)
    if sheet and len(worlds) > 1:
        cols = min(6, len(worlds))
        rows = math.ceil(len(worlds) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(3 * cols, 3 * rows), squeeze=False)
        for ax, world in zip(axes.flat, worlds):
            draw_world(ax, world, legend=False)
        for ax in axes.flat[len(worlds) :]:
            ax.axis("off")
        path = out / "contact_sheet.png"
        _save(fig, path)
        paths.append(path)
    return paths
