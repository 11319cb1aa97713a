"""``SimConfig``: the simulator's parameters, with the paper's defaults."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from toolkit.errors import AutosearchError


#: Largest value of each setting. Far beyond any robot or sensor, they keep every sum
#: of the simulator finite (e.g. steps x dt) and every buffer allocatable.
_LIMITS = {"robot_radius": 100.0, "dt": 3600.0, "max_steps": 1_000_000, "lidar_range": 10_000.0,
           "camera_range": 10_000.0, "collision_penalty": 1e9, "v_max": 100.0, "w_max": 100.0,
           "crop_size": 1024, "crop_resolution": 100.0}
_LIMIT_REASON = "give metres, seconds and radians of a real robot"


#: Settings added after files recording a SimConfig (datasets, checkpoints, run
#: folders) were first written: a file without one was made with this value.
ADDED_FIELDS = {"crop_pooling": False}


def with_added(saved: dict[str, Any]) -> dict[str, Any]:
    """A SimConfig saved as a dict, with the value of every ``ADDED_FIELDS`` it lacks."""
    return {**ADDED_FIELDS, **(saved or {})}


def saved_value(saved: dict[str, Any], name: str) -> Any:
    """Setting ``name`` of a SimConfig saved as a dict (None where it is missing)."""
    return with_added(saved).get(name)


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Parameters of a batched search simulation (SI units)."""

    robot_radius: float = 0.35
    """Robot disc radius, m (the paper's robot is 0.70 m across)."""
    dt: float = 0.5
    """Time per step, s (the paper acts twice a second)."""
    max_steps: int = 1000
    """Steps per episode before truncation (the paper: 1000 steps = 500 s)."""
    lidar_beams: int = 36
    """LiDAR beams, evenly spaced over 360 degrees, the first along the heading."""
    lidar_range: float = 100.0
    """LiDAR range, m."""
    camera_range: float = 5.0
    """Camera range, m: cells whose centre is within it can be searched."""
    camera_fov: float = math.pi / 2
    """Camera horizontal field of view, rad, centred on the heading."""
    collision_penalty: float = -200.0
    """Reward of a step that ends in a collision (which also terminates the episode)."""
    v_min: float = 0.0
    """Lowest linear speed, m/s (RobLearn's robot does not reverse)."""
    v_max: float = 0.6
    """Highest linear speed, m/s."""
    w_max: float = 1.25
    """Highest angular speed magnitude, rad/s."""
    discrete_actions: bool = False
    """Use RobLearn's 7 discrete actions (an index per env) instead of (v, w)."""
    random_start: bool = False
    """Start episodes at a uniformly drawn reachable cell with a random heading instead
    of the world's start pose."""
    substep_fraction: float = 0.25
    """Longest motion sub-step as a fraction of the grid resolution: collisions are
    checked after every sub-step, so no wall of one cell can be crossed."""
    crop_size: int = 32
    """Side of the egocentric map and searched-area crops, in crop cells (0: none)."""
    crop_resolution: float = 0.5
    """Metres per crop cell at the finest scale."""
    crop_scales: tuple[int, ...] = (1,)
    """Scale factors of the crops: scale k covers crop_size * crop_resolution * k m."""
    crop_pooling: bool = False
    """A crop cell two or more world cells wide reads an axis-aligned block of cells
    centred on it, the largest power of two that fits in its width, up to 32 x 32: the
    map is occupied if a known cell of the block is (or the block leaves the grid),
    else free if a cell is known, else unknown; searched is the searched share (steps
    of 1 / 200). Off, it reads the one
    cell under its centre, which misses most thin walls (a 2 m cell over 0.5 m walls,
    a 0.5 m cell over a 0.05 m map)."""

    def __post_init__(self) -> None:
        positive = ("robot_radius", "dt", "lidar_range", "camera_range", "camera_fov", "v_max", "w_max",
                    "substep_fraction", "crop_resolution")
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise AutosearchError(f"SimConfig.{name} must be a positive number, got {value!r}")
        for name in ("max_steps", "lidar_beams"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value > 0):
                raise AutosearchError(f"SimConfig.{name} must be a positive integer, got {value!r}")
        if not (isinstance(self.crop_size, int) and self.crop_size >= 0):
            raise AutosearchError(f"SimConfig.crop_size must be a non-negative integer, got {self.crop_size!r}")
        if self.camera_fov > 2 * math.pi:
            raise AutosearchError(f"SimConfig.camera_fov must be at most 2 pi, got {self.camera_fov}")
        if not 0 <= self.v_min <= self.v_max:
            raise AutosearchError(f"SimConfig needs 0 <= v_min <= v_max, got {self.v_min} and {self.v_max}")
        if self.substep_fraction > 0.5:
            raise AutosearchError("SimConfig.substep_fraction must be at most 0.5 so walls cannot be crossed")
        if not self.crop_scales or not all(isinstance(s, int) and s >= 1 for s in self.crop_scales):
            raise AutosearchError(f"SimConfig.crop_scales must be integers >= 1, got {self.crop_scales!r}")
        if self.lidar_beams > 4096:
            raise AutosearchError(f"SimConfig.lidar_beams must be at most 4096, got {self.lidar_beams}")
        for name in ("collision_penalty", "v_min"):
            value = getattr(self, name)
            if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise AutosearchError(f"SimConfig.{name} must be a finite number, got {value!r}")
        for name, limit in _LIMITS.items():
            value = getattr(self, name)
            if abs(value) > limit:
                raise AutosearchError(f"SimConfig.{name} must be at most {limit:g} in size, got {value!r}: "
                                      f"{_LIMIT_REASON}")
        if len(self.crop_scales) > 8 or max(self.crop_scales) > 64:
            raise AutosearchError(f"SimConfig.crop_scales: at most 8 scales of at most 64, got {self.crop_scales!r}")

    def to_dict(self) -> dict[str, Any]:
        """The resolved config as plain JSON types."""
        d = dataclasses.asdict(self)
        d["crop_scales"] = list(self.crop_scales)
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SimConfig:
        """Build from a dict (e.g. a config file), checking types, naming unknown keys."""
        from toolkit.settings import from_mapping

        return from_mapping(cls, data, "sim")
