"""``FrontierPolicy``: camera (CFE) and map (MFE) frontier exploration, and their
oracles, as a batched policy over a ``BatchSim`` (the ``toolkit.policy`` protocol).

It reads only what the robot has sensed (the sim's LiDAR map and searched layers) and
its pose; the oracle variants plan paths on the ground truth instead. Every env has its
own alpha (drawn per episode from its stream), world and planner state.
"""

from __future__ import annotations


import numba
import numpy as np

from toolkit.errors import AutosearchError
from toolkit.frontier import planner
from toolkit.frontier.config import FrontierConfig  # noqa: F401 (its home for callers)
from toolkit.frontier.constants import CAMERA, GROUND_TRUTH, MAP, ROBOT_MAP
from toolkit.frontier.state import Params, PlannerState, Templates
from toolkit.frontier.tables import allocate, geometry, ground_truth_templates
from toolkit.policy import BasePolicy
from toolkit.sim.batch import BatchSim
from toolkit.sim.render import Overlay
from toolkit.sim.rng import fill_uniform

METHODS = {
    "camera-frontier": (CAMERA, ROBOT_MAP),
    "map-frontier": (MAP, ROBOT_MAP),
    "oracle-camera-frontier": (CAMERA, GROUND_TRUTH),
    "oracle-map-frontier": (MAP, GROUND_TRUTH),
}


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


class FrontierPolicy(BasePolicy):
    """Batched frontier exploration driving ``sim`` (worlds of any resolutions).

    Args:
        sim: the simulator it will drive (its size and worlds fix the buffers).
        method: one of ``METHODS``.
        alpha_range: (lo, hi); each episode draws its alpha uniformly from its own
            policy stream (lo == hi: fixed).
        config: planner parameters.
    """

    def __init__(self, sim: BatchSim, method: str, alpha_range=(0.5, 0.5), config: FrontierConfig | None = None,
                 recovery: bool = True):
        if method not in METHODS:
            raise AutosearchError(f"unknown method {method!r}: use one of {', '.join(METHODS)}")
        self.method = method
        self.config = config = config or FrontierConfig()
        self._kind, self._mode = METHODS[method]
        self.alpha_range = check_alpha_range(*alpha_range)
        if sim.config.discrete_actions:
            raise AutosearchError("frontier planners drive continuous (v, w) actions: use discrete_actions=False")
        n = sim.num_envs
        self._geo = geo = geometry(sim, config)
        # float64 throughout (counts too), so that the kernels compile once for any config
        self._params = Params(
            method=self._kind, mode=self._mode, replan=float(config.replan_interval), reach=float(config.reach),
            lookahead=float(config.lookahead), turn=float(config.turn_threshold), v_max=float(sim.config.v_max),
            w_max=float(sim.config.w_max), dt=float(sim.config.dt), deadline_speed=float(config.deadline_speed),
            deadline_slack=float(config.deadline_slack), radius=float(sim.config.robot_radius),
            substep=float(sim.config.substep_fraction), margin=float(config.clearance / 2), recovery=bool(recovery))
        self.state = PlannerState(
            alpha=np.full(n, np.nan), waypoint=np.full(n, -1, np.int64), path=np.zeros((n, config.path_cap), np.int64),
            path_len=np.zeros(n, np.int64), path_pos=np.zeros(n, np.int64), n_escape=np.zeros(n, np.int64),
            escape_need=np.zeros(n), path_need=np.zeros(n), since_plan=np.zeros(n, np.int64),
            deadline=np.zeros(n, np.int64), black=np.zeros((n, config.blacklist_size), np.int64),
            n_black=np.zeros(n, np.int64), black_next=np.zeros(n, np.int64), exhausted=np.zeros(n, bool),
            recover=np.zeros(n, np.int64), recovered=np.zeros(n, bool), map_complete=np.zeros(n, bool),
            decisions=np.zeros(n, np.int64), forced=np.full(n, -1, np.int64),
            stats=np.zeros((n, 4)),
        )
        self._actions = np.zeros((n, 2))
        self._maps, self._scratch = allocate(sim, geo, self._mode, numba.config.NUMBA_NUM_THREADS)
        self._templates = (ground_truth_templates(sim, geo) if self._mode == GROUND_TRUTH else
                           Templates(np.zeros(0, np.float32), np.zeros(0, np.uint8), np.zeros(1, np.int64),
                                     np.zeros(0, np.uint16), np.zeros(0, np.uint16), np.zeros(0, np.uint8),
                                     np.zeros(1, np.int64)))

    # Views of the state, for tests and tools.
    @property
    def alpha(self) -> np.ndarray:
        return self.state.alpha

    @property
    def decisions(self) -> np.ndarray:
        return self.state.decisions

    @property
    def actions(self) -> np.ndarray:
        """float (N, 2): the (v, w) of the last ``act`` (this object's buffer)."""
        return self._actions

    @property
    def oracle(self) -> bool:
        """Plans on the ground truth, not on the robot's own map."""
        return self._mode == GROUND_TRUTH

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
        for a in (st.path_len, st.path_pos, st.n_escape, st.since_plan, st.deadline, st.n_black, st.black_next,
                  st.decisions, st.recover):
            a[env_ids] = 0
        st.forced[env_ids] = -1
        for flag in (st.exhausted, st.recovered, st.map_complete):
            flag[env_ids] = False
        self._maps.fresh[env_ids] = True  # reset at the env's next step, in the kernel

    def kernel_args(self, sim: BatchSim) -> tuple:
        """What the planner's kernels take for ``sim``: (params, env state, world
        arrays, planes, geometry, templates, maps, planner state, scratch)."""
        return (self._params, sim.env_state, sim.store.arrays, sim.planes, self._geo, self._templates, self._maps,
                self.state, self._scratch)

    def act(self, obs, sim: BatchSim) -> np.ndarray:
        p, env, ws, planes, geo, tm, em, st, scratch = self.kernel_args(sim)
        planner.frontier_actions(p, env, ws, planes, geo, tm, em, st, self._actions, scratch)
        return self._actions

    def episode_info(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        """Per-episode figures of the envs that just finished (before they begin again)."""
        st = self.state
        return {"alpha": st.alpha[env_ids].copy(), "decisions": st.decisions[env_ids].copy(),
                "exhausted": st.exhausted[env_ids].copy(), "map_complete": st.map_complete[env_ids].copy()}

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
