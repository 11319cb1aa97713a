"""``FrontierConfig``: the planners' parameters."""

from __future__ import annotations

import dataclasses

from toolkit.errors import AutosearchError


@dataclasses.dataclass(frozen=True)
class FrontierConfig:
    """Planner parameters (SI units). The costmap follows Nav2's inflation layer: see
    ``toolkit.frontier.costmap``."""

    clearance: float = 0.02
    """The margin plans keep, m: cells whose centre lies within robot radius + this of a
    known obstacle are lethal to a plan (0.74 m doorways at 0.5 m cells with the
    paper's robot: the 3 x 3 neighbourhood of a wall cell is lethal). A preference, not
    a wall: when a plan finds no candidate keeping it, it is retried where the robot
    itself fits (radius alone, the simulator's rule; the cells inside the margin dear),
    so a doorway the robot only just fits stays a way on."""
    inflation_radius: float = 1.0
    """Inflation cost reaches this far from obstacles, m (Nav2's ``inflation_radius``);
    at most the lethal distance: no inflation."""
    cost_scaling_factor: float = 3.0
    """Inflation cost exp(-factor (d - lethal)) per metre of clearance beyond the
    lethal distance, 1/m (Nav2's ``cost_scaling_factor``): a step into a cell costs
    its length times 1 plus that cost, 2 at the lethal edge, 1.14 at 1 m from a wall
    with the defaults."""
    plan_resolution: float = 0.5
    """Cell side of the planning graph, m: grids finer than this plan on blocks of
    floor(plan_resolution / res) cells a side (paths are then refined on the grid)."""
    utility_radius: float = 5.0
    """Radius of the utility disc around a candidate, m (the camera's range)."""
    min_cost: float = 1.0
    """Candidates nearer than this path length are skipped (the robot is there), m."""
    replan_interval: int = 10
    """Replan at least every this many steps."""
    reach: float = 0.5
    """A waypoint counts as reached within this distance, m."""
    lookahead: float = 1.0
    """Path-following lookahead, m."""
    turn_threshold: float = 0.6
    """Heading error above which the robot turns in place, rad."""
    deadline_speed: float = 0.5
    """A waypoint must be reached at this fraction of v_max over its path length ..."""
    deadline_slack: int = 20
    """... plus this many steps, or it is blacklisted."""
    blacklist_radius: float = 1.0
    """Candidates within this distance (Chebyshev) of a blacklisted waypoint are skipped, m."""
    blacklist_size: int = 64
    """Blacklisted waypoints remembered per env (oldest forgotten first)."""
    recheck_distance: float = 10.0
    """Path ahead re-checked for new obstacles every step, m."""
    escape_distance: float = 1.0
    """How far a robot standing in a lethal cell may search for traversable space, m."""
    path_cap: int = 4096
    """Longest stored path, cells (longer paths are followed in pieces)."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "clearance" and v >= 0 or f.name != "clearance" and v > 0:
                continue
            raise AutosearchError(f"FrontierConfig.{f.name} must be positive (clearance non-negative), got {v!r}")
