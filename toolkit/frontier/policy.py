"""``FrontierPolicy``: camera (CFE) and map (MFE) frontier exploration, and their
oracles, as a batched policy over a ``BatchSim`` (the ``toolkit.policy`` protocol).

It reads only what the robot has sensed (the sim's LiDAR map and searched layers) and
its pose; the oracle variants plan paths on the ground truth instead. Every env has its
own alpha (drawn per episode from its stream), world and planner state.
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
from toolkit.policy import BasePolicy
from toolkit.sim.batch import BatchSim
from toolkit.sim.render import Overlay
from toolkit.sim.rng import fill_uniform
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


def footprints(sim: BatchSim, config: FrontierConfig) -> planner.Footprints:
    """The per-world footprint and utility-disc tables of ``sim``'s worlds."""
    drs, dcs, hws, cells, min_cost, black = [], [], [], [], [], []
    for res in sim.store.res:
        foot = disc_footprint(sim.config.robot_radius + config.margin, float(res))
        k = foot.shape[0] // 2
        dr, dc = np.nonzero(foot)
        drs.append((dr - k).astype(np.int64))
        dcs.append((dc - k).astype(np.int64))
        hw = disc_half_widths(config.utility_radius / res)
        hws.append(hw)
        cells.append(float(2 * hw.sum() + len(hw)))
        min_cost.append(config.min_cost / res)
        black.append(math.ceil(config.blacklist_radius / res))

    def offsets(parts):
        return np.concatenate([[0], np.cumsum([len(p) for p in parts])]).astype(np.int64)

    return planner.Footprints(np.concatenate(drs), np.concatenate(dcs), offsets(drs), np.concatenate(hws),
                              offsets(hws), np.array(cells), np.array(min_cost), np.array(black, np.int64))


class FrontierPolicy(BasePolicy):
    """Batched frontier exploration driving ``sim`` (worlds of any resolutions).

    Args:
        sim: the simulator it will drive (its size and worlds fix the buffers).
        method: one of ``METHODS``.
        alpha_range: (lo, hi); each episode draws its alpha uniformly from its own
            policy stream (lo == hi: fixed).
        config: planner parameters.
    """

    def __init__(self, sim: BatchSim, method: str, alpha_range=(0.5, 0.5), config: FrontierConfig | None = None):
        if method not in METHODS:
            raise AutosearchError(f"unknown method {method!r}: use one of {', '.join(METHODS)}")
        self.method = method
        self.config = config = config or FrontierConfig()
        self._kind, self._mode = METHODS[method]
        self.alpha_range = check_alpha_range(*alpha_range)
        if sim.config.discrete_actions:
            raise AutosearchError("frontier planners drive continuous (v, w) actions: use discrete_actions=False")
        n = sim.num_envs
        self._foot = footprints(sim, config)
        q = np.zeros(planner.N_PARAMS)
        q[planner.Q_REPLAN] = config.replan_interval
        q[planner.Q_REACH] = config.reach
        q[planner.Q_LOOKAHEAD] = config.lookahead
        q[planner.Q_TURN] = config.turn_threshold
        q[planner.Q_VMAX] = sim.config.v_max
        q[planner.Q_WMAX] = sim.config.w_max
        q[planner.Q_DT] = sim.config.dt
        q[planner.Q_DEADLINE_SPEED] = config.deadline_speed
        q[planner.Q_DEADLINE_SLACK] = config.deadline_slack
        q[planner.Q_CHECK_AHEAD] = config.check_ahead
        self._params = q
        self.state = planner.PlannerState(
            alpha=np.full(n, np.nan), waypoint=np.full(n, -1, np.int64), path=np.zeros((n, config.path_cap), np.int64),
            path_len=np.zeros(n, np.int64), path_pos=np.zeros(n, np.int64), since_plan=np.zeros(n, np.int64),
            deadline=np.zeros(n, np.int64), black=np.zeros((n, config.blacklist_size), np.int64),
            n_black=np.zeros(n, np.int64), black_next=np.zeros(n, np.int64), exhausted=np.zeros(n, bool),
            decisions=np.zeros(n, np.int64), stats=np.zeros((n, 4)),
        )
        self._actions = np.zeros((n, 2))
        t, cells = numba.config.NUMBA_NUM_THREADS, int((sim.store.rows * sim.store.cols).max())
        self._scratch = planner.Scratch(np.full((t, 7, cells), -1, np.int64), np.zeros((t, cells), bool),
                                        np.zeros(t, np.int64))

    # Views of the state, for tests and tools.
    @property
    def alpha(self) -> np.ndarray:
        return self.state.alpha

    @property
    def decisions(self) -> np.ndarray:
        return self.state.decisions

    @property
    def exhausted(self) -> np.ndarray:
        return self.state.exhausted

    def begin_episodes(self, env_ids: np.ndarray, streams: np.ndarray) -> None:
        """Clear the planner state of ``env_ids`` and draw each one's alpha from its
        episode's stream."""
        env_ids = np.asarray(env_ids, np.int64)
        u = np.zeros((len(env_ids), 1))
        fill_uniform(np.array(streams, np.uint64), np.arange(len(env_ids), dtype=np.int64), u)
        lo, hi = self.alpha_range
        st = self.state
        st.alpha[env_ids] = lo + (hi - lo) * u[:, 0]
        st.waypoint[env_ids] = -1
        for a in (st.path_len, st.path_pos, st.since_plan, st.deadline, st.n_black, st.black_next, st.decisions):
            a[env_ids] = 0
        st.exhausted[env_ids] = False

    def act(self, obs, sim: BatchSim) -> np.ndarray:
        planner.frontier_actions(self._mode, self._kind, self._params, sim.env_state, sim.store.arrays, sim.planes,
                                 self._foot, self.state, self._actions, self._scratch)
        return self._actions

    def episode_info(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        """Per-episode figures of the envs that just finished (before they begin again)."""
        st = self.state
        return {"alpha": st.alpha[env_ids].copy(), "decisions": st.decisions[env_ids].copy(),
                "exhausted": st.exhausted[env_ids].copy()}

    def overlays(self, env: int, sim: BatchSim) -> list[Overlay]:
        """The remaining path (orange) and the waypoint (blue) of ``env``, in metres."""
        st = self.state
        w = sim.world[env]
        cols, res, (ox, oy) = int(sim.store.cols[w]), float(sim.store.res[w]), sim.store.origin[w]
        cells = st.path[env, st.path_pos[env]: st.path_len[env]]
        xy = np.stack([ox + (cells % cols + 0.5) * res, oy + (cells // cols + 0.5) * res], 1)
        waypoint = xy[-1:] if st.waypoint[env] >= 0 and len(xy) else np.zeros((0, 2))
        return [Overlay(xy, (255, 140, 0), False), Overlay(waypoint, (0, 160, 255), True)]


def build(sim: BatchSim, cfg) -> FrontierPolicy:
    """The frontier method ``cfg.method`` for ``sim`` (the method registry's builder)."""
    return FrontierPolicy(sim, cfg.method, cfg.alpha_range, cfg.frontier)
