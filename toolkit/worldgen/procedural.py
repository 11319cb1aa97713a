"""What the procedural generators (``tunnel``, ``urban``) share.

Argument checks that name the allowed range, the per-attempt random stream, smooth
noise, :func:`finalise`, which turns a raw occupancy grid into a validated
:class:`~toolkit.worldgen.world.World` whose free space is one region the robot can
reach, and :class:`ProceduralGenerator`, the base of both generators (knob dict,
attempt loop, provenance). A generator is an object with ``generate(seed, name=...) ->
World`` and a ``from_difficulty(difficulty, size_m, resolution)`` classmethod
(:class:`WorldGenerator`).

Determinism: every random draw of a world's layout comes from
``numpy.random.default_rng(SeedSequence(seed, spawn_key=(attempt,)))``; no global RNG,
no iteration over sets, nothing that depends on the number of threads. Its artifacts
are placed afterwards from a stream of their own (``artifact_sites.artifact_rng``), so
they change no layout draw.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any, Callable, ClassVar, Protocol, Self

import numpy as np
from scipy import ndimage

from toolkit.errors import AutosearchError
from toolkit.worldgen.artifact_sites import ARTIFACT_STREAM, artifact_rng, place_artifacts
from toolkit.worldgen.artifacts import TUNNEL_TYPES, URBAN_TYPES
from toolkit.worldgen.constants import (
    DEFAULT_RESOLUTION,
    FREE,
    GRID_DTYPE,
    MAX_GRID_CELLS_PER_SIDE,
    OCCUPIED,
    ROBOT_RADIUS,
)
from toolkit.worldgen.world import World, disc_footprint, keep_reachable, nearest_start

#: Smallest and largest side of a procedural world, metres. Below 40 m a world has no
#: room for more than one junction or building; 300 m is the paper's map size.
MIN_SIZE_M = 40.0
MAX_SIZE_M = 300.0

#: Coarsest grid a generator draws, metres per cell: coarser cells cannot represent
#: 2 m tunnels or 0.5 m walls.
MAX_RESOLUTION_M = 1.0

#: Layout attempts per world before the one closest to the accepted area range is kept.
MAX_ATTEMPTS = 8

#: Artifact types per world kind: those of the SubT circuit of the same kind.
ARTIFACT_TYPES_BY_KIND = {"tunnel": TUNNEL_TYPES, "urban": URBAN_TYPES}


class WorldGenerator(Protocol):
    """What ``gen-worlds`` needs from a procedural generator."""

    kind: str
    size_m: float
    resolution: float
    difficulty: float

    def generate(self, seed: int, name: str | None = None) -> World:
        """The world of ``seed`` (deterministic)."""
        ...

    @classmethod
    def from_difficulty(cls, difficulty: float, size_m: float, resolution: float = 0.5) -> "WorldGenerator":
        """The knobs of ``difficulty`` in [0, 1] for a square of ``size_m``."""
        ...


# --- argument checks --------------------------------------------------------------
def check_difficulty(difficulty: Any) -> float:
    """``difficulty`` as a float, or ``AutosearchError`` if it is not in [0, 1]."""
    try:
        d = float(difficulty)
    except (TypeError, ValueError):
        d = math.nan
    if not 0.0 <= d <= 1.0:
        raise AutosearchError(f"difficulty must be a number in [0, 1], got {difficulty!r}")
    return d


def check_size(size_m: Any) -> float:
    """``size_m`` as a float, or ``AutosearchError`` if it is not in [40, 300] m."""
    try:
        s = float(size_m)
    except (TypeError, ValueError):
        s = math.nan
    if not MIN_SIZE_M <= s <= MAX_SIZE_M:
        raise AutosearchError(
            f"world size must be between {MIN_SIZE_M:g} and {MAX_SIZE_M:g} m, got {size_m!r}"
        )
    return s


def check_resolution(resolution: Any, size_m: float) -> float:
    """``resolution`` as a float, or ``AutosearchError`` if it is not in
    (0, 1] m per cell or gives more than ``MAX_GRID_CELLS_PER_SIDE`` cells per side."""
    try:
        r = float(resolution)
    except (TypeError, ValueError):
        r = math.nan
    if not 0.0 < r <= MAX_RESOLUTION_M:
        raise AutosearchError(
            f"resolution must be in (0, {MAX_RESOLUTION_M:g}] m per cell, got {resolution!r}"
        )
    if size_m / r > MAX_GRID_CELLS_PER_SIDE:
        raise AutosearchError(
            f"resolution {r:g} m gives {size_m / r:.0f} cells per side for a {size_m:g} m world; "
            f"the limit is {MAX_GRID_CELLS_PER_SIDE}: use a resolution of at least "
            f"{size_m / MAX_GRID_CELLS_PER_SIDE:.3g} m"
        )
    return r


def check_seed(seed: Any) -> int:
    """``seed`` as an int, or ``AutosearchError`` if it is not a non-negative integer."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise AutosearchError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def check_unit(name: str, value: float) -> None:
    """``AutosearchError`` unless ``value`` is a probability-like knob in [0, 1]."""
    if not 0.0 <= value <= 1.0:
        raise AutosearchError(f"{name} must be in [0, 1], got {value!r}")


def check_between(name: str, value: float, lo: float, hi: float, unit: str = "m") -> None:
    """``AutosearchError`` unless ``lo <= value <= hi``."""
    if not lo <= value <= hi:
        raise AutosearchError(f"{name} must be between {lo:g} and {hi:g} {unit}, got {value!r}".rstrip())


# --- helpers ------------------------------------------------------------------------
def lerp(a: float, b: float, t: float) -> float:
    """``a`` at t = 0, ``b`` at t = 1."""
    return a + (b - a) * t


def ramp(easy: float, hard: float, difficulty: float, digits: int = 3) -> float:
    """A knob at ``difficulty``: ``easy`` at 0 to ``hard`` at 1, rounded to ``digits``
    decimals so that the knobs a world records read as short numbers."""
    return round(lerp(easy, hard, difficulty), digits)


def grid_side(size_m: float, resolution: float) -> int:
    """Cells per side of a square world of ``size_m`` at ``resolution``."""
    return max(int(round(size_m / resolution)), 1)


def attempt_rng(seed: int, attempt: int) -> np.random.Generator:
    """The random stream of layout attempt ``attempt`` of world ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(attempt,)))


def passage_cells(resolution: float) -> int:
    """Fewest free cells across a straight gap that the robot disc can pass through.

    The robot's centre may stand on a cell whose disc footprint (``disc_footprint``)
    is free; across a gap that is the footprint's middle row, e.g. 3 cells at 0.5 m
    (1.5 m), 3 at 0.25 m (0.75 m), 1 at 1 m.
    """
    foot = disc_footprint(ROBOT_RADIUS, resolution)
    return int(foot[foot.shape[0] // 2].sum())


def smooth_noise(rng: np.random.Generator, shape: tuple[int, int], sigma_cells: float) -> np.ndarray:
    """float32 (H, W) Gaussian-smoothed white noise scaled to unit standard deviation."""
    white = rng.standard_normal(shape, dtype=np.float32)
    field = ndimage.gaussian_filter(white, sigma=max(sigma_cells, 0.5), mode="wrap")
    std = float(field.std())
    return field / std if std > 0 else field


def finalise(
    free: np.ndarray,
    *,
    resolution: float,
    start_xy: tuple[float, float],
    yaw: float,
    name: str,
    kind: str,
    difficulty: float,
    provenance: dict[str, Any],
) -> World:
    """A validated ``World`` from a bool (H, W) free mask.

    The start is the allowed pose nearest to ``start_xy``; free cells the robot disc
    cannot reach from it (or see from where it can reach) become occupied, so the
    world's free space is one region: ``world.reachable_free`` is every free cell.
    """
    grid = np.where(free, FREE, OCCUPIED).astype(GRID_DTYPE)
    start = nearest_start(grid, resolution, (0.0, 0.0), start_xy[0], start_xy[1], yaw)
    world = World(
        grid=grid,
        resolution=resolution,
        origin=(0.0, 0.0),
        start=start,
        name=name,
        kind=kind,
        difficulty=difficulty,
        provenance=provenance,
    )
    return keep_reachable(world)


def generate_in_range(
    build: Callable[[int], World],
    fraction_range: tuple[float, float],
    size_m: float,
) -> World:
    """Build attempts 0, 1, ... until the reachable area / ``size_m``² lies in
    ``fraction_range``; after ``MAX_ATTEMPTS`` the attempt closest to the range.

    ``build(attempt)`` must be deterministic; so the result is.
    """
    lo, hi = fraction_range
    best: tuple[float, World] | None = None
    for attempt in range(MAX_ATTEMPTS):
        world = build(attempt)
        frac = world.reachable_area_m2 / (size_m * size_m)
        if lo <= frac <= hi:
            return world
        miss = lo - frac if frac < lo else frac - hi
        if best is None or miss < best[0]:
            best = (miss, world)
    assert best is not None
    return best[1]


class ProceduralGenerator:
    """Base of the procedural generators (frozen dataclasses of knobs).

    A subclass sets ``kind`` and ``REACHABLE_FRACTION_RANGE``, declares the fields
    ``size_m``, ``resolution`` and ``difficulty`` among its knobs, checks its own knobs
    in :meth:`_check_knobs`, sets them for a difficulty in :meth:`_knobs_for` and draws
    the free mask of one layout attempt in :meth:`_draw`; this class checks the common
    knobs, builds a generator for a difficulty (:meth:`from_difficulty`), lists the knobs
    (:meth:`params`), runs the attempt loop (:meth:`generate`) and records the provenance.
    """

    kind: ClassVar[str]
    """World kind, also the default name prefix and the provenance's ``generator``."""
    REACHABLE_FRACTION_RANGE: ClassVar[tuple[float, float]]
    """Accepted reachable area / size_m² (see :func:`generate_in_range`)."""

    size_m: float
    resolution: float
    difficulty: float

    def __post_init__(self) -> None:
        size = check_size(self.size_m)
        check_resolution(self.resolution, size)
        check_difficulty(self.difficulty)
        self._check_knobs(size)

    def _check_knobs(self, size: float) -> None:
        """``AutosearchError`` unless the generator's own knobs are valid for ``size`` m."""
        raise NotImplementedError

    def _check_units(self, *names: str) -> None:
        """``AutosearchError`` unless each knob of ``names`` is in [0, 1]."""
        for name in names:
            check_unit(name, getattr(self, name))

    @classmethod
    def from_difficulty(cls, difficulty: float, size_m: float, resolution: float = DEFAULT_RESOLUTION) -> Self:
        """The generator for ``difficulty`` in [0, 1] on a square of ``size_m`` metres:
        the knobs of :meth:`_knobs_for` (whose docstring says what harder means), with
        ``difficulty`` as the label its worlds carry."""
        d = check_difficulty(difficulty)
        size = check_size(size_m)
        check_resolution(resolution, size)
        return cls(size_m=size, resolution=float(resolution), difficulty=d, **cls._knobs_for(d, size))

    @staticmethod
    def _knobs_for(d: float, size: float) -> dict[str, Any]:
        """The generator's own knobs at the checked difficulty ``d`` on a ``size`` m square."""
        raise NotImplementedError

    def params(self) -> dict[str, Any]:
        """All knobs (JSON-serialisable), without the difficulty label."""
        out = dataclasses.asdict(self)  # type: ignore[call-overload]
        out.pop("difficulty")
        return out

    def generate(self, seed: int, name: str | None = None) -> World:
        """The world of ``seed``: same seed and knobs, byte-identical grid.

        Its name defaults to ``f"{kind}-{seed}"``; its provenance is ``{"generator":
        kind, "params": ..., "seed": ..., "difficulty": ..., "attempt": ...,
        "artifacts": ...}`` (``attempt``: which layout stream passed the area check;
        ``artifacts``: how many were placed, from which stream). The artifacts come
        from ``artifact_sites.place_artifacts`` with the artifact stream of that attempt.
        """
        seed = check_seed(seed)
        name = name if name is not None else f"{self.kind}-{seed}"
        world = generate_in_range(lambda a: self._build(seed, a, name), self.REACHABLE_FRACTION_RANGE, self.size_m)
        attempt = world.provenance["attempt"]
        artifacts = place_artifacts(world, artifact_rng(seed, attempt), ARTIFACT_TYPES_BY_KIND[self.kind])
        provenance = {**world.provenance, "artifacts": {
            "count": len(artifacts), "placement": "toolkit.worldgen.artifact_sites",
            "spawn_key": [ARTIFACT_STREAM, attempt]}}
        return dataclasses.replace(world, artifacts=artifacts, provenance=provenance)

    @staticmethod
    def _layout_rng(seed: int, attempt: int) -> np.random.Generator:
        """The random stream of layout attempt ``attempt`` of a checked ``seed``."""
        return attempt_rng(check_seed(seed), attempt)

    def _draw(self, rng: np.random.Generator) -> tuple[np.ndarray, tuple[float, float], float]:
        """``(free, start_xy, yaw)`` of one layout attempt: the bool (H, W) free mask,
        where the robot should start (metres) and its heading, all drawn from ``rng``."""
        raise NotImplementedError

    def _build(self, seed: int, attempt: int, name: str) -> World:
        free, start_xy, yaw = self._draw(attempt_rng(seed, attempt))
        provenance = {
            "generator": self.kind,
            "params": self.params(),
            "seed": seed,
            "difficulty": self.difficulty,
            "attempt": attempt,
        }
        return finalise(
            free,
            resolution=self.resolution,
            start_xy=start_xy,
            yaw=yaw,
            name=name,
            kind=self.kind,
            difficulty=self.difficulty,
            provenance=provenance,
        )
