"""``FrontierPolicy``: camera (CFE) and map (MFE) frontier exploration, and their
oracles, as a batched policy over a ``BatchSim``.

It reads only what the robot has sensed (the sim's LiDAR map and searched layers) and
its pose; the oracle variants plan paths on the ground truth instead. Every env has its
own alpha (drawn per episode from ``alpha_range``), world and planner state.
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

from toolkit.errors import AutosearchError
from toolkit.frontier import planner
from toolkit.frontier.candidates import CAMERA, MAP, disc_half_widths
from toolkit.frontier.grid import GROUND_TRUTH, ROBOT_MAP
from toolkit.sim.batch import BatchSim
from toolkit.sim.rng import env_states
from toolkit.worldgen.world import disc_footprint

METHODS = {
    "camera-frontier": (CAMERA, ROBOT_MAP),
    "map-frontier": (MAP, ROBOT_MAP),
    "oracle-camera-frontier": (CAMERA, GROUND_TRUTH),
    "oracle-map-frontier": (MAP, GROUND_TRUTH),
}


@dataclasses.dataclass(frozen=True)
class FrontierConfig:
    """Planner parameters (SI units)."""

    margin: float = 0.1
    """Clearance beyond the robot radius that traversable cells keep from known walls, m."""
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
    check_ahead: int = 20
    """Path cells ahead re-checked for new obstacles every step."""
    path_cap: int = 4096
    """Longest stored path, cells (longer paths are followed in pieces)."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "margin" and v >= 0 or f.name != "margin" and v > 0:
                continue
            raise AutosearchError(f"FrontierConfig.{f.name} must be positive (margin non-negative), got {v!r}")


#: The policy's alpha streams are those of ``seed + ALPHA_SEED_OFFSET``, apart from the
#: sim's streams of ``seed``.
ALPHA_SEED_OFFSET = 7919


def check_alpha_range(lo: float, hi: float) -> tuple[float, float]:
    """Validate an alpha range inside [0, 1]."""
    if not (0.0 <= lo <= 1.0 and 0.0 <= hi <= 1.0):
        raise AutosearchError(f"alpha must lie in [0, 1], got {lo} and {hi}")
    if lo > hi:
        raise AutosearchError(f"alpha range {lo} {hi}: LO must not exceed HI")
    return float(lo), float(hi)


class FrontierPolicy:
    """Batched frontier exploration driving ``sim``.

    Args:
        sim: the simulator it will drive (its size and worlds fix the buffers).
        method: one of ``METHODS``.
        alpha_range: (lo, hi); each episode draws its alpha uniformly (lo == hi: fixed).
        config: planner parameters.
        seed: seed of the per-env alpha streams.
    """

    def __init__(self, sim: BatchSim, method: str, alpha_range=(0.5, 0.5), config: FrontierConfig | None = None,
                 seed: int = 0):
        if method not in METHODS:
            raise AutosearchError(f"unknown method {method!r}: use one of {', '.join(METHODS)}")
        self.method = method
        self.config = config = config or FrontierConfig()
        self._kind, self._mode = METHODS[method]
        lo, hi = check_alpha_range(*alpha_range)
        if sim.config.discrete_actions:
            raise AutosearchError("frontier planners drive continuous (v, w) actions: use discrete_actions=False")
        n = sim.num_envs
        res = float(sim.store.res.min())
        if not np.allclose(sim.store.res, res):
            raise AutosearchError("frontier planners need every world of the bank at one resolution")
        foot = disc_footprint(sim.config.robot_radius + config.margin, res)
        k = foot.shape[0] // 2
        dr, dc = np.nonzero(foot)
        self._foot_dr = (dr - k).astype(np.int64)
        self._foot_dc = (dc - k).astype(np.int64)
        self._half_widths = disc_half_widths(config.utility_radius / res)
        q = np.zeros(planner.N_PARAMS)
        q[planner.Q_ALPHA_LO], q[planner.Q_ALPHA_HI] = lo, hi
        q[planner.Q_MIN_COST] = config.min_cost / res
        q[planner.Q_REPLAN] = config.replan_interval
        q[planner.Q_REACH] = config.reach
        q[planner.Q_LOOKAHEAD] = config.lookahead
        q[planner.Q_TURN] = config.turn_threshold
        q[planner.Q_VMAX] = sim.config.v_max
        q[planner.Q_WMAX] = sim.config.w_max
        q[planner.Q_DT] = sim.config.dt
        q[planner.Q_DEADLINE_SPEED] = config.deadline_speed
        q[planner.Q_DEADLINE_SLACK] = config.deadline_slack
        q[planner.Q_BLACK_RADIUS] = math.ceil(config.blacklist_radius / res)
        q[planner.Q_CHECK_AHEAD] = config.check_ahead
        q[planner.Q_DISC_CELLS] = float(2 * self._half_widths.sum() + len(self._half_widths))
        self._params = q
        # Its own streams, apart from the sim's; env k's stream is the same in any batch.
        self.rng = env_states(seed + ALPHA_SEED_OFFSET, n, sim.env_offset)
        self.alpha = np.zeros(n)
        self.waypoint = np.full(n, -1, np.int64)
        self.path = np.zeros((n, config.path_cap), np.int64)
        self.path_len = np.zeros(n, np.int64)
        self.path_pos = np.zeros(n, np.int64)
        self.since_plan = np.zeros(n, np.int64)
        self.deadline = np.zeros(n, np.int64)
        self.blacklist = np.zeros((n, config.blacklist_size), np.int64)
        self.n_black = np.zeros(n, np.int64)
        self._black_next = np.zeros(n, np.int64)
        self.exhausted = np.zeros(n, bool)
        self.decisions = np.zeros(n, np.int64)
        self.last_decision = np.zeros((n, 4))  # candidates, d, u, cost (cells)
        self._actions = np.zeros((n, 2))
        # Planning buffers per numba thread over the largest world (see grid.dijkstra).
        t, cells = numba.config.NUMBA_NUM_THREADS, int((sim.store.rows * sim.store.cols).max())
        self._scratch = np.full((t, 7, cells), -1, np.int64)
        self._trav = np.zeros((t, cells), bool)
        self._stamps = np.zeros(t, np.int64)

    def __call__(self, obs, sim: BatchSim) -> np.ndarray:
        s = sim.store
        planner.frontier_actions(
            self._mode, self._kind, self._params, sim.pose, sim.world, sim.t, sim.known, sim.occupied, sim.searched,
            s.grids, s.offset, s.rows, s.cols, s.res, s.origin, self._foot_dr, self._foot_dc, self._half_widths,
            self.rng, self.alpha, self.waypoint, self.path, self.path_len, self.path_pos, self.since_plan,
            self.deadline, self.blacklist, self.n_black, self._black_next, self.exhausted, self.decisions,
            self.last_decision, self._actions, self._scratch, self._trav, self._stamps,
        )
        return self._actions

    def episode_info(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        """Per-episode figures of the envs that just finished (before their next call)."""
        return {"alpha": self.alpha[env_ids], "decisions": self.decisions[env_ids],
                "exhausted": self.exhausted[env_ids]}

    def waypoint_xy(self, env: int, sim: BatchSim) -> tuple[np.ndarray, np.ndarray]:
        """(waypoint (1, 2) or (0, 2), remaining path (K, 2)) of ``env`` in metres, for drawing."""
        w = sim.world[env]
        cols, res, (ox, oy) = int(sim.store.cols[w]), float(sim.store.res[w]), sim.store.origin[w]
        cells = self.path[env, self.path_pos[env]: self.path_len[env]]
        xy = np.stack([ox + (cells % cols + 0.5) * res, oy + (cells // cols + 0.5) * res], 1)
        return (xy[-1:] if self.waypoint[env] >= 0 and len(xy) else np.zeros((0, 2))), xy
