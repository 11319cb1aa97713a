"""The ``.dot`` tile graph: parsing it and checking a world's free space against it
(``check_dot``, ``DotCheck``)."""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from toolkit.errors import AutosearchError
from toolkit.worldgen.constants import ROBOT_RADIUS
from toolkit.worldgen.subt.catalog import default_catalog, load_catalog
from toolkit.worldgen.subt.constants import STAGING_NAME
from toolkit.worldgen.subt.files import read_bytes
from toolkit.worldgen.subt.joins import FOUR, body_pieces, tiles_joined, tile_masks
from toolkit.worldgen.subt.layout import Layout, build_layout
from toolkit.worldgen.subt.sdf import parse_sdf
from toolkit.worldgen.world import World, disc_fits

_DOT_VERTEX = re.compile(r'^\s*(\d+)\s*\[\s*label\s*=\s*"([^"]*)"')
_DOT_EDGE = re.compile(r"^\s*(\d+)\s*--\s*(\d+)")


def parse_dot(path: str | os.PathLike) -> tuple[dict[int, str], list[tuple[int, int]]]:
    """Read a tile graph: ({vertex id: include name}, [(a, b), ...]).

    Vertices are labelled ``"N::Type::tile_N"``; vertex 0 is the base station and maps to
    ``STAGING_NAME``.
    """
    path = Path(path)
    raw = read_bytes(path, "SubT tile graph", "pass the .dot file beside the world's .sdf")
    text = re.sub(r"/\*.*?\*/", "", raw.decode("utf-8", errors="replace"), flags=re.S)
    vertices: dict[int, str] = {}
    edges: list[tuple[int, int]] = []
    for line in text.splitlines():
        m = _DOT_VERTEX.match(line)
        if m:
            vid = int(m.group(1))
            parts = m.group(2).split("::")
            vertices[vid] = STAGING_NAME if vid == 0 else parts[-1].strip()
            continue
        m = _DOT_EDGE.match(line)
        if m:
            edges.append((int(m.group(1)), int(m.group(2))))
    if not edges and not vertices:
        raise AutosearchError(f"SubT tile graph {str(path)!r} has no vertices or edges: pass the .dot file written by tile_tsv.py")
    return vertices, edges


@dataclasses.dataclass(frozen=True)
class DotCheck:
    """Result of checking a world's free space against its ``.dot`` tile graph.

    Attributes:
        tiles: tile vertices of the graph (the base station vertex 0 not counted).
        edges: edges of the graph (those touching vertex 0 are checked against the
            staging area).
        joined: edges whose two tiles are joined.
        failing: one ``"A -- B: reason"`` line per edge that is not joined.
        regions: distinct robot-reachable regions (4-connected cells where the robot disc
            fits, whole map) holding cells of the graph's tiles and of the staging area;
            compare with ``graph_components``.
        graph_components: connected components of the graph (a tile the graph leaves
            without edges is a component of its own).
        unlisted_joins: ``"A -- B"`` for tile pairs that the free space joins directly
            (same test as for edges) but the graph does not list: over-joins, mostly
            storeys stacked in one cell that overlap once projected to 2-D.
        tiles_not_in_graph: structural tiles of the world that are no vertex of the graph.
        split_tiles: tiles whose body (free rectangles) is not one robot-reachable piece
            inside the tile's own cells (or has no room for the robot at all).
        criterion: how "joined" is decided.
    """

    tiles: int
    edges: int
    joined: int
    failing: tuple[str, ...]
    regions: int
    graph_components: int
    unlisted_joins: tuple[str, ...]
    tiles_not_in_graph: tuple[str, ...]
    split_tiles: tuple[str, ...]
    criterion: str

    @property
    def ok(self) -> bool:
        """Every edge is joined and no tile is split."""
        return self.joined == self.edges and not self.split_tiles

    def as_dict(self) -> dict[str, Any]:
        """JSON-serialisable summary (what provenance records)."""
        return {
            "tiles": self.tiles,
            "edges": self.edges,
            "edges_joined": self.joined,
            "failing": list(self.failing),
            "regions": self.regions,
            "graph_components": self.graph_components,
            "unlisted_joins": list(self.unlisted_joins),
            "tiles_not_in_graph": list(self.tiles_not_in_graph),
            "split_tiles": list(self.split_tiles),
            "criterion": self.criterion,
        }


DOT_CRITERION = (
    "robot-reachable: cells where a disc of the robot radius fits, 4-connected; an edge "
    "A -- B is joined when one such region, restricted to the union of A's and B's own "
    "cells (free rectangles and opening carves), holds body cells (free rectangles) of "
    "both; vertex 0 (base station) is the staging area"
)


def _graph_components(vertices: Iterable[int], edges: Sequence[tuple[int, int]]) -> int:
    parent = {v: v for v in vertices}
    for a, b in edges:
        parent.setdefault(a, a)
        parent.setdefault(b, b)

    def find(v: int) -> int:
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for a, b in edges:
        parent[find(a)] = find(b)
    return len({find(v) for v in parent})


def check_layout(
    grid: np.ndarray,
    res: float,
    origin: tuple[float, float],
    layout: Layout,
    vertices: dict[int, str],
    edges: Sequence[tuple[int, int]],
) -> DotCheck:
    fits = disc_fits(grid, ROBOT_RADIUS, res)
    labels, _ = ndimage.label(fits, structure=FOUR)
    index = {t.name: i for i, t in enumerate(layout.tiles)}
    masks = tile_masks(layout.tiles, origin, res, grid.shape)
    # the regions holding the graph's tiles' cells (global)
    regions: set[int] = set()
    for tname in vertices.values():
        if tname not in index:
            continue
        (r0, r1, c0, c1), _own, body = masks[index[tname]]
        ids = np.unique(labels[r0:r1, c0:c1][body])
        regions.update(int(i) for i in ids if i > 0)
    joined = 0
    failing = []
    listed: set[frozenset[int]] = set()
    for a, b in edges:
        na, nb = vertices.get(a), vertices.get(b)
        label = f"{na or a} -- {nb or b}"
        gone = [str(n or v) for n, v in ((na, a), (nb, b)) if n not in index]
        if gone:
            failing.append(f"{label}: {', '.join(gone)} not a tile of the world")
            continue
        ia, ib = index[na], index[nb]  # type: ignore[index]
        listed.add(frozenset((ia, ib)))
        if tiles_joined(fits, masks[ia], masks[ib]):
            joined += 1
        else:
            failing.append(f"{label}: not joined")
    # tile pairs the graph does not list but the free space joins directly (e.g. storeys
    # stacked in one cell, which overlap once projected)
    bb = np.array([m[0] for m in masks]).reshape(-1, 4)
    near = (
        (bb[:, None, 0] <= bb[None, :, 1])
        & (bb[None, :, 0] <= bb[:, None, 1])
        & (bb[:, None, 2] <= bb[None, :, 3])
        & (bb[None, :, 2] <= bb[:, None, 3])
    )
    in_graph = set(vertices.values())
    unlisted = []
    for i, j in zip(*np.nonzero(np.triu(near, 1))):
        ti, tj = layout.tiles[i], layout.tiles[j]
        if frozenset((int(i), int(j))) in listed or ti.name not in in_graph or tj.name not in in_graph:
            continue
        if tiles_joined(fits, masks[i], masks[j]):
            unlisted.append(f"{ti.name} -- {tj.name}")
    not_in_graph = tuple(t.name for t in layout.tiles if t.name not in in_graph and t is not layout.staging)
    split = tuple(t.name for t, m in zip(layout.tiles, masks) if body_pieces(fits, m) != 1)
    tiles = sum(1 for v in vertices if v != 0)
    return DotCheck(
        tiles=tiles,
        edges=len(edges),
        joined=joined,
        failing=tuple(failing),
        regions=len(regions),
        graph_components=_graph_components(vertices, edges),
        unlisted_joins=tuple(unlisted),
        tiles_not_in_graph=not_in_graph,
        split_tiles=split,
        criterion=DOT_CRITERION,
    )


def check_dot(
    world_or_grid: World | np.ndarray,
    sdf_path: str | os.PathLike,
    dot_path: str | os.PathLike | None = None,
    *,
    catalog_path: str | os.PathLike | None = None,
    resolution: float | None = None,
    origin: tuple[float, float] | None = None,
) -> DotCheck:
    """Check that the free space of a world joins every pair of tiles its ``.dot`` graph
    joins (criterion: ``DOT_CRITERION``).

    Args:
        world_or_grid: a ``World`` imported from ``sdf_path``, or a uint8 (H, W) grid
            (0 free / 1 occupied, row 0 = lowest y) with ``resolution`` and ``origin``.
        sdf_path: the world file the grid was drawn from (gives each tile's cells).
        dot_path: the tile graph; default: the ``.dot`` beside ``sdf_path``.
        catalog_path: the tile catalog; default as for ``import_subt``.
    """
    if isinstance(world_or_grid, World):
        grid, res, org = world_or_grid.grid, world_or_grid.resolution, world_or_grid.origin
    else:
        grid = np.asarray(world_or_grid)
        if grid.ndim != 2 or resolution is None or origin is None:
            raise AutosearchError("check_dot: pass a World, or a 2-D grid with resolution= and origin=")
        res, org = float(resolution), (float(origin[0]), float(origin[1]))
    sdf_path = Path(sdf_path)
    dot_path = Path(dot_path) if dot_path is not None else sdf_path.with_suffix(".dot")
    catalog = load_catalog(catalog_path if catalog_path is not None else default_catalog(sdf_path))
    raw = read_bytes(sdf_path, "SubT world", "pass the path of a SubT world .sdf")
    layout = build_layout(parse_sdf(raw, str(sdf_path)), catalog, res, str(sdf_path))
    vertices, edges = parse_dot(dot_path)
    return check_layout(grid, res, org, layout, vertices, edges)
