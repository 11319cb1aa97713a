"""The ``World``: a ground-truth occupancy grid with its frame, start pose and provenance.

Derived maps (clearance, the region a robot disc can reach from the start) are computed
on demand with scipy's distance transforms and labelling and cached on the instance.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
import unicodedata
from typing import Any

import numpy as np
from scipy import ndimage

from toolkit.errors import AutosearchError
from toolkit.worldgen.artifacts import Artifact, to_artifacts
from toolkit.worldgen.constants import (
    DEFAULT_RESOLUTION,
    FREE,
    GRID_DTYPE,
    MAX_COORDINATE,
    MAX_GRID_CELLS_PER_SIDE,
    MAX_NAME_LENGTH,
    MAX_RESOLUTION,
    MIN_RESOLUTION,
    OCCUPIED,
    ROBOT_RADIUS,
    START_MARGIN,
)

# 8-connectivity for free space: a camera's line of sight can pass diagonally between
# cells, so a region joined only at a corner is still one region for coverage.
_EIGHT = np.ones((3, 3), dtype=bool)
# 4-connectivity for the robot's centre: a disc that fits at two 4-adjacent cell centres
# also fits everywhere between them on the grid (obstacle squares sit on integer
# centres), which is not true of diagonal moves.
_FOUR = ndimage.generate_binary_structure(2, 1)


def disc_footprint(radius: float, resolution: float) -> np.ndarray:
    """Cells whose square a disc of ``radius`` centred on a cell centre overlaps.

    Returns a bool array (2k+1, 2k+1) of offsets (dr, dc), centre at (k, k). The
    distance from a cell centre to the square at offset (dr, dc) is
    ``res * hypot(max(|dr| - 1/2, 0), max(|dc| - 1/2, 0))``; the disc overlaps it when
    that is strictly below the radius (touching is not overlapping).
    """
    k = max(int(math.ceil(radius / resolution)), 0)
    d = np.abs(np.arange(-k, k + 1, dtype=np.float64))
    gap = np.maximum(d - 0.5, 0.0) * resolution
    return np.hypot(gap[:, None], gap[None, :]) < radius


def disc_fits(grid: np.ndarray, radius: float, resolution: float) -> np.ndarray:
    """Bool (H, W): a disc of ``radius`` centred on the cell overlaps no occupied cell.

    Outside the grid counts as occupied.
    """
    foot = disc_footprint(radius, resolution)
    k = foot.shape[0] // 2
    occupied = np.pad(grid != FREE, k, constant_values=True)
    hit = ndimage.binary_dilation(occupied, structure=foot)
    return ~hit[k : k + grid.shape[0], k : k + grid.shape[1]]


#: Characters that reorder the text printed after them (a name must not disguise itself).
_BIDI_CONTROLS = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")


def check_name(name: object, what: str = "world name") -> str:
    """``name`` if it is a usable world name: a non-empty string of at most
    ``MAX_NAME_LENGTH`` characters without control characters (newlines, escapes)."""
    if not isinstance(name, str) or not name.strip():
        raise AutosearchError(f"{what} must be a non-empty string, got {name!r}")
    if len(name) > MAX_NAME_LENGTH:
        raise AutosearchError(f"{what} {name[:40]!r}... has {len(name):,} characters; the limit is {MAX_NAME_LENGTH}: "
                              "choose a shorter name")
    bad = sorted({c for c in name if unicodedata.category(c) in ("Cc", "Zl", "Zp") or c in _BIDI_CONTROLS})
    if bad:
        raise AutosearchError(f"{what} {name!r} holds control characters ({', '.join(map(repr, bad))}): "
                              "choose a name of printable characters")
    return name


def _number(value: object, what: str) -> float:
    """``value`` as a finite float (not a bool, string or None)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise AutosearchError(f"{what} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise AutosearchError(f"{what} must be a finite number, got {value!r}")
    return v


def check_resolution(value: object, what: str = "resolution") -> float:
    """``value`` as metres per cell in [``MIN_RESOLUTION``, ``MAX_RESOLUTION``]."""
    v = _number(value, what)
    if not MIN_RESOLUTION <= v <= MAX_RESOLUTION:
        raise AutosearchError(f"{what} must be between {MIN_RESOLUTION:g} and {MAX_RESOLUTION:g} metres per cell, "
                              f"got {value!r}")
    return v


def _plain(values) -> list:
    return [v.item() if isinstance(v, np.generic) else v for v in values]


def check_point(values: object, what: str, n: int = 2) -> tuple[float, ...]:
    """``values`` as ``n`` finite numbers of magnitude at most ``MAX_COORDINATE``
    (metres, and radians for a yaw)."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__") or len(values) != n:
        names = "(x, y)" if n == 2 else "(x, y, yaw)"
        raise AutosearchError(f"{what} must be {n} numbers {names}, got {values!r}")
    try:
        out = tuple(_number(v, what) for v in values)
    except AutosearchError:
        raise AutosearchError(f"{what} must be {n} finite numbers, got {_plain(values)!r}") from None
    if max(abs(v) for v in out) > MAX_COORDINATE:
        raise AutosearchError(f"{what} {_plain(values)!r} lies more than {MAX_COORDINATE:g} m from the frame's origin: "
                              "give coordinates in metres of the map frame")
    return out


def grid_checksum(grid: np.ndarray) -> str:
    """SHA-256 of a grid's shape and bytes, to name a world's content."""
    h = hashlib.sha256(f"{grid.shape[0]}x{grid.shape[1]}:".encode())
    h.update(np.ascontiguousarray(grid, dtype=GRID_DTYPE).tobytes())
    return h.hexdigest()


@dataclasses.dataclass(eq=False)
class World:
    """One search world.

    Attributes:
        grid: uint8 (H, W) ground truth, 0 free / 1 occupied, ``grid[row, col]``,
            row 0 = lowest y. Stored read-only.
        resolution: metres per cell.
        origin: world (x, y) of the grid's lower-left corner, metres.
        start: start pose (x, y, yaw) in metres and radians; its cell must leave room
            for a disc of ``ROBOT_RADIUS + START_MARGIN``.
        name: unique name inside a bank.
        kind: where the world comes from: ``tunnel``, ``urban`` (procedural),
            ``subt-urban``, ``subt-tunnel`` (SubT tile worlds), ``rosmap``, ``image``.
        difficulty: in [0, 1]; procedural worlds map it to their knobs.
        split: ``train``, ``test`` or ``""`` (no split), for held-out evaluation.
        provenance: JSON-serialisable dict: generator, parameters and seed, or source
            file and its SHA-256, plus what is approximate.
        artifacts: what a search is scored on besides area (``toolkit.worldgen.artifacts``):
            each on a free cell of the grid; empty for worlds without any.
    """

    grid: np.ndarray
    resolution: float = DEFAULT_RESOLUTION
    origin: tuple[float, float] = (0.0, 0.0)
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = "world"
    kind: str = "image"
    difficulty: float = 0.0
    split: str = ""
    provenance: dict[str, Any] = dataclasses.field(default_factory=dict)
    artifacts: tuple[Artifact, ...] = ()

    def __post_init__(self) -> None:
        self.name = check_name(self.name)
        grid = np.asarray(self.grid)
        if grid.ndim != 2 or grid.size == 0:
            raise AutosearchError(f"world {self.name!r}: grid must be a non-empty 2-D array, got shape {grid.shape}")
        if max(grid.shape) > MAX_GRID_CELLS_PER_SIDE:
            raise AutosearchError(
                f"world {self.name!r}: grid {grid.shape[0]}x{grid.shape[1]} exceeds the limit of "
                f"{MAX_GRID_CELLS_PER_SIDE} cells per side; use a coarser resolution"
            )
        if not np.isin(grid, (FREE, OCCUPIED)).all():
            raise AutosearchError(f"world {self.name!r}: grid values must be 0 (free) or 1 (occupied)")
        grid = np.ascontiguousarray(grid, dtype=GRID_DTYPE)
        grid.setflags(write=False)
        self.grid = grid
        where = f"world {self.name!r}:"
        self.resolution = check_resolution(self.resolution, f"{where} resolution")
        self.origin = check_point(self.origin, f"{where} origin")  # type: ignore[assignment]
        self.start = check_point(self.start, f"{where} start", 3)  # type: ignore[assignment]
        difficulty = _number(self.difficulty, f"{where} difficulty")
        if not 0.0 <= difficulty <= 1.0:
            raise AutosearchError(f"{where} difficulty must be in [0, 1], got {self.difficulty}")
        self.difficulty = difficulty
        if not isinstance(self.kind, str) or not isinstance(self.provenance, dict):
            raise AutosearchError(f"{where} kind must be a string and provenance a mapping")
        if self.split not in ("", "train", "test"):
            raise AutosearchError(f"world {self.name!r}: split must be 'train', 'test' or '', got {self.split!r}")
        if not point_on(self.start_fits, self.resolution, self.origin, self.start[0], self.start[1]):
            raise AutosearchError(
                f"world {self.name!r}: start ({self.start[0]:.2f}, {self.start[1]:.2f}) is not in free space "
                f"with {ROBOT_RADIUS + START_MARGIN:.2f} m clearance; choose another start "
                f"(or a map with free space around it)"
            )
        self.artifacts = to_artifacts(self.artifacts, self.name)
        free = grid == FREE
        for a in self.artifacts:
            if not point_on(free, self.resolution, self.origin, a.x, a.y):
                # the camera only ever searches free cells: such an artifact could never be found
                raise AutosearchError(
                    f"world {self.name!r}: artifact {a.type!r} at ({a.x:.2f}, {a.y:.2f}) is not on a free cell "
                    "of the grid; move it onto free space"
                )

    # --- frame -------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the grid."""
        return self.grid.shape  # type: ignore[return-value]

    @property
    def size_m(self) -> tuple[float, float]:
        """(width along x, height along y) in metres."""
        return (self.grid.shape[1] * self.resolution, self.grid.shape[0] * self.resolution)

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of the cell containing world point (x, y); may lie outside the grid."""
        return _cell_at(self.resolution, self.origin, x, y)

    def centre_of(self, row: int, col: int) -> tuple[float, float]:
        """World (x, y) of the centre of cell (row, col)."""
        return (
            self.origin[0] + (col + 0.5) * self.resolution,
            self.origin[1] + (row + 0.5) * self.resolution,
        )

    # --- derived maps ------------------------------------------------------------
    @functools.cached_property
    def clearance(self) -> np.ndarray:
        """float32 (H, W): metres from each cell centre to the centre of the nearest
        occupied cell (0 on occupied cells); outside the grid counts as occupied."""
        free = np.pad(self.grid == FREE, 1, constant_values=False)
        dist = ndimage.distance_transform_edt(free)[1:-1, 1:-1] * self.resolution
        return dist.astype(np.float32)

    @functools.cached_property
    def start_fits(self) -> np.ndarray:
        """Bool (H, W): cells where a start pose is allowed (robot radius plus margin)."""
        return disc_fits(self.grid, ROBOT_RADIUS + START_MARGIN, self.resolution)

    def reachable_for(self, radius: float) -> np.ndarray:
        """Bool (H, W): cell centres a disc of ``radius`` m can reach from the start,
        moving between 4-adjacent cells without overlapping an occupied cell (empty if
        the start itself leaves no room for it). Cached per radius."""
        cache = self.__dict__.setdefault("_reachable_by_radius", {})
        if radius not in cache:
            fits = disc_fits(self.grid, radius, self.resolution)
            labels, _ = ndimage.label(fits, structure=_FOUR)
            r, c = self.cell_of(self.start[0], self.start[1])
            cache[radius] = (labels == labels[r, c]) & fits
        return cache[radius]

    def reachable_free_for(self, radius: float) -> np.ndarray:
        """Bool (H, W): free cells joined (8-connected through free cells) to a cell a
        disc of ``radius`` can reach: what a camera on such a robot could possibly see,
        the denominator of coverage. Cached per radius."""
        cache = self.__dict__.setdefault("_reachable_free_by_radius", {})
        if radius not in cache:
            labels, _ = ndimage.label(self.grid == FREE, structure=_EIGHT)
            ids = np.unique(labels[self.reachable_for(radius)])
            cache[radius] = np.isin(labels, ids[ids > 0])
        return cache[radius]

    @property
    def reachable(self) -> np.ndarray:
        """``reachable_for`` the paper's robot radius (``ROBOT_RADIUS``)."""
        return self.reachable_for(ROBOT_RADIUS)

    @property
    def reachable_free(self) -> np.ndarray:
        """``reachable_free_for`` the paper's robot radius."""
        return self.reachable_free_for(ROBOT_RADIUS)

    @property
    def cell_area(self) -> float:
        """Area of one cell, m²."""
        return self.resolution**2

    @property
    def free_area_m2(self) -> float:
        """Area of all free cells, m²."""
        return float(np.count_nonzero(self.grid == FREE)) * self.cell_area

    @property
    def reachable_area_m2(self) -> float:
        """Area of ``reachable_free``, m²."""
        return self.reachable_area_for(ROBOT_RADIUS)

    def reachable_area_for(self, radius: float) -> float:
        """Area of ``reachable_free_for(radius)``, m²."""
        return float(np.count_nonzero(self.reachable_free_for(radius))) * self.cell_area

    @property
    def checksum(self) -> str:
        """SHA-256 of the grid."""
        return grid_checksum(self.grid)

    def metadata(self) -> dict[str, Any]:
        """Everything but the grid, JSON-serialisable (what a bank lists)."""
        return {
            "name": self.name,
            "kind": self.kind,
            "shape": list(self.shape),
            "resolution": self.resolution,
            "origin": list(self.origin),
            "start": list(self.start),
            "difficulty": self.difficulty,
            "split": self.split,
            "provenance": self.provenance,
            "artifacts": [a.as_dict() for a in self.artifacts],
        }


def _cell_at(resolution: float, origin: tuple[float, float], x: float, y: float) -> tuple[int, int]:
    """(row, col) of the cell containing world point (x, y) on a grid whose lower-left
    corner is at ``origin``; may lie outside the grid."""
    return (int(math.floor((y - origin[1]) / resolution)), int(math.floor((x - origin[0]) / resolution)))


def point_on(mask: np.ndarray, resolution: float, origin: tuple[float, float], x: float, y: float) -> bool:
    """Whether world point (x, y) lies on a cell that ``mask`` (bool (H, W), the grid's
    cells) marks; a point off the grid lies on none."""
    r, c = _cell_at(resolution, origin, x, y)
    return 0 <= r < mask.shape[0] and 0 <= c < mask.shape[1] and bool(mask[r, c])


def _nearest_marked_pose(
    mask: np.ndarray, resolution: float, origin: tuple[float, float], x: float, y: float, yaw: float
) -> tuple[float, float, float]:
    """(x, y, yaw) itself when the point lies on a cell ``mask`` (bool (H, W), at least
    one cell marked) marks, else the centre of the marked cell nearest to the point's
    cell (first in row-major order among equally near ones)."""
    if point_on(mask, resolution, origin, x, y):
        return (float(x), float(y), float(yaw))
    r0, c0 = _cell_at(resolution, origin, x, y)
    rows, cols = np.nonzero(mask)
    i = int(np.argmin((rows - r0) ** 2 + (cols - c0) ** 2))
    return (origin[0] + (cols[i] + 0.5) * resolution, origin[1] + (rows[i] + 0.5) * resolution, float(yaw))


def nearest_start(
    grid: np.ndarray,
    resolution: float,
    origin: tuple[float, float],
    x: float,
    y: float,
    yaw: float = 0.0,
) -> tuple[float, float, float]:
    """The allowed start pose nearest to world point (x, y).

    Allowed: the cell leaves room for ``ROBOT_RADIUS + START_MARGIN``. Returns the cell
    centre if the cell of (x, y) is not itself allowed. Raises ``AutosearchError`` when
    no cell of the grid is allowed.
    """
    x, y, yaw = check_point((x, y, yaw), "start", 3)
    resolution = check_resolution(resolution)
    fits = disc_fits(grid, ROBOT_RADIUS + START_MARGIN, resolution)
    if not fits.any():
        raise AutosearchError(
            f"no free start: no cell leaves {ROBOT_RADIUS + START_MARGIN:.2f} m of clearance for the robot; "
            "the world is too cramped at this resolution (for a map, also check negate and free_thresh)"
        )
    return _nearest_marked_pose(fits, resolution, origin, x, y, yaw)


#: Regions within this fraction of the largest one's size count as "as large": the
#: default start goes to the one of them nearest the preferred point.
REGION_SIZE_TOLERANCE = 0.1


def _largest_regions(grid: np.ndarray, resolution: float, fits: np.ndarray) -> np.ndarray:
    """Bool (H, W): the cells of the regions ``default_start`` chooses among.

    Regions are the 4-connected cell centres where the robot disc fits (as
    ``World.reachable``), sized in cells; only those holding a cell of ``fits`` (bool
    (H, W), the allowed start cells) count, and of those the ones at least (1 -
    ``REGION_SIZE_TOLERANCE``) as large as the largest.
    """
    labels, n = ndimage.label(disc_fits(grid, ROBOT_RADIUS, resolution), structure=_FOUR)
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    sizes[0] = 0
    has_start = np.zeros(n + 1, bool)
    has_start[labels[fits]] = True
    sizes[~has_start] = 0
    big = sizes >= (1.0 - REGION_SIZE_TOLERANCE) * sizes.max()
    big[0] = False
    return big[labels]


def default_start(
    grid: np.ndarray,
    resolution: float,
    origin: tuple[float, float],
    x: float,
    y: float,
    yaw: float = 0.0,
) -> tuple[float, float, float]:
    """A start pose in the largest region a robot of ``ROBOT_RADIUS`` can reach, near
    world point (x, y): a map's origin is often a corner or a pocket of a SLAM map.

    Regions: cell centres where the robot disc fits, 4-connected (as ``World.reachable``),
    sized in cells, holding at least one cell that leaves room for a start
    (``ROBOT_RADIUS + START_MARGIN``). Among the regions at least (1 -
    ``REGION_SIZE_TOLERANCE``) as large as the largest, the one with the allowed cell
    nearest (x, y) wins, and the start is that cell (the point itself if its cell is
    allowed and in the region). Raises ``AutosearchError`` when no cell is allowed.
    """
    fits = disc_fits(grid, ROBOT_RADIUS + START_MARGIN, resolution)
    if not fits.any():
        return nearest_start(grid, resolution, origin, x, y, yaw)  # raises its error
    return _nearest_marked_pose(fits & _largest_regions(grid, resolution, fits), resolution, origin, x, y, yaw)


def reachable_warning(world: World) -> str | None:
    """A warning when the robot can reach under half of the world's free area from its
    start (a start in a pocket, or a map of disjoint parts), else None."""
    free, reach = world.free_area_m2, world.reachable_area_m2
    if free > 0 and reach < 0.5 * free:
        return (f"warning: the robot reaches {reach:,.1f} m² of {free:,.1f} m² free ({100 * reach / free:.0f} %) "
                "from its start: pass --start X,Y inside the region to search")
    return None


def keep_reachable(world: World) -> World:
    """A copy of ``world`` whose free cells outside ``reachable_free`` are occupied, so
    that all its free space is one region the robot can search (its artifacts must lie
    in that region)."""
    grid = np.where(world.reachable_free, FREE, OCCUPIED).astype(GRID_DTYPE)
    return dataclasses.replace(world, grid=grid)
