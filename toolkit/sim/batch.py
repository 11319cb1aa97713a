"""``BatchSim``: N search environments stepped together by numba kernels.

One step of every env: clip the action, drive the unicycle in sub-steps (a collision
ends the episode with the penalty), then the camera marks newly searched cells (reward =
new m² / dt) and the LiDAR scans and maps. Finished envs reset automatically; a hook
may choose each one's next world and start first.

Observations: the keys of ``toolkit.sim.observation`` (``lidar``, ``map``,
``searched``, ``last_action``, ``time``; float32, batch axis first; none reads the
ground truth), in ``BatchSim.obs``.

Artifacts (``toolkit.sim.artifacts``): an artifact of the env's world counts as found
the first time the camera searches its cell; ``artifact_step`` holds the step of each
first sighting, ``artifacts_found`` the count this episode, ``artifacts_new`` the count
found by the last step.

The returned arrays are the simulator's own buffers, overwritten by the next step:
copy what you keep.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numba
import numpy as np

from toolkit.errors import AutosearchError
from toolkit.sim import kernels, observation
from toolkit.sim.artifacts import NOT_FOUND, STEP_DTYPE, Sightings
from toolkit.sim.bits import EMPTY_BOX, unpack_plane
from toolkit.sim.config import SimConfig
from toolkit.sim.constants import DISCRETE_ACTIONS, EPISODE_FIELDS, MAP_OBS_VALUE, PLANE_DTYPE, POSE_DTYPE
from toolkit.sim.geometry import disc_collides
from toolkit.sim.rng import env_states
from toolkit.sim.sensors import CAMERA_SLOPES
from toolkit.sim.state import Crops, EnvState, Planes, StepOut
from toolkit.threads import set_numba_threads
from toolkit.sim.worldstore import WorldStore
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.world import World

ResetHook = Callable[[np.ndarray, "BatchSim"], None]


class BatchSim:
    """N envs over the worlds of one bank.

    Args:
        worlds: a WorldBank (or list of World), held once for all envs.
        config: simulator parameters.
        num_envs: N.
        seed: seed of the per-env random streams (random starts).
        world_ids: (N,) initial world index per env; default env i on world i mod W.
        env_offset: index of env 0 in the global stream numbering: a sim with
            ``env_offset=k`` and one env behaves exactly as env k of a larger batch.
        num_threads: numba threads (None: leave numba's setting).
        reset_hook: called as ``hook(env_ids, sim)`` once per step with the envs that
            just finished, before they reset; it may set ``sim.next_world[env_ids]``
            and ``sim.next_start[env_ids]`` (NaN rows: default start).
        autoreset: reset finished envs inside ``step`` (default). Without it a
            finished env keeps its final state until ``reset()`` (recorders use this).
    """

    def __init__(
        self,
        worlds: WorldBank | Sequence[World],
        config: SimConfig | None = None,
        num_envs: int = 1,
        seed: int = 0,
        world_ids: Sequence[int] | np.ndarray | None = None,
        env_offset: int = 0,
        num_threads: int | None = None,
        reset_hook: ResetHook | None = None,
        autoreset: bool = True,
    ):
        self.config = config = config or SimConfig()
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise AutosearchError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.store = store = WorldStore.from_worlds(worlds, config)
        self.num_envs = n = int(num_envs)
        if num_threads is not None:
            set_numba_threads(num_threads)
        if world_ids is None:
            world_ids = np.arange(n) % len(store)
        self.next_world = self._check_world_ids(world_ids)
        self.next_start = np.full((n, 3), np.nan, dtype=POSE_DTYPE)
        self.reset_hook = reset_hook
        self.autoreset = autoreset
        self._params = kernels.params_vector(config)
        beams = 2 * np.pi * np.arange(config.lidar_beams) / config.lidar_beams
        self._beams = np.stack([np.cos(beams), np.sin(beams)], axis=1)  # float64 (beams, 2)
        self._scales = np.array(config.crop_scales, dtype=np.int64)

        b = store.max_words
        self.known = np.zeros((n, b), PLANE_DTYPE)
        self.occupied = np.zeros((n, b), PLANE_DTYPE)
        self.searched = np.zeros((n, b), PLANE_DTYPE)
        # Cells the sensors may have marked in each env's planes since its last reset:
        # a reset clears only their tiles, so whoever writes a plane by hand must widen
        # the box too (see ``bits``).
        self.touched = np.tile(np.array(EMPTY_BOX, np.int64), (n, 1))
        self.world = np.zeros(n, np.int64)
        self.pose = np.zeros((n, 3), POSE_DTYPE)
        self.t = np.zeros(n, np.int64)
        self.t_start = np.zeros(n, np.int64)
        """Step at which each env's episode began (0, unless ``stagger`` moved it)."""
        self.searched_cells = np.zeros(n, np.int64)
        self.path_m = np.zeros(n, np.float64)
        self.seed, self.env_offset = seed, env_offset
        self.rng = env_states(seed, n, env_offset)
        self.active = np.ones(n, bool)
        """Envs that step (an idle slot of a rollout is set inactive: it is skipped)."""

        self.obs = observation.allocate(config, n)
        self.reward = np.zeros(n, np.float32)
        self.terminated = np.zeros(n, bool)
        self.truncated = np.zeros(n, bool)
        self.done = np.zeros(n, bool)
        self.episode = np.zeros((n, len(EPISODE_FIELDS)), np.float64)
        self._act = np.zeros((n, 2), np.float64)
        self._slopes = np.empty((n, 2, 2, CAMERA_SLOPES))  # each env's camera scratch
        # each numba thread's crop scratch (the cells of a crop row)
        self._cells = np.empty((numba.config.NUMBA_NUM_THREADS, 2, config.crop_size), np.uint64)
        self._all = np.ones(n, bool)
        arts = store.artifacts
        self._has_artifacts = bool(arts.row.size)  # no artifacts: the kernels never call the detector
        self.artifact_step = np.full((n, int(arts.counts.max())), NOT_FOUND, STEP_DTYPE)
        """int32 (N, K): step at which the env first saw each artifact of its world
        (column j: artifact j of the world's list), ``NOT_FOUND`` (-1) until then."""
        self.artifacts_found = np.zeros(n, np.int64)
        """int64 (N,): artifacts found this episode."""
        self.artifacts_new = np.zeros(n, np.int64)
        """int64 (N,): artifacts found by the last step. Those in view at a reset count
        in ``artifacts_found`` only, as the area seen at a reset earns no reward."""
        self._limits = np.array([[config.v_min, -config.w_max], [config.v_max, config.w_max]], np.float64)

    # --- kernel argument groups (built per call: callers may replace an array) -------
    @property
    def env_state(self) -> EnvState:
        return EnvState(self.world, self.pose, self.t, self.t_start, self.searched_cells, self.path_m, self.rng,
                        self.active)

    @property
    def planes(self) -> Planes:
        return Planes(self.known, self.occupied, self.searched, self.touched)

    @property
    def sightings(self) -> Sightings:
        return Sightings(self.artifact_step, self.artifacts_found, self.artifacts_new)

    @property
    def crops(self) -> Crops:
        c = self.config
        return Crops(c.crop_size, c.crop_resolution, self._scales, c.crop_pooling, MAP_OBS_VALUE, c.max_steps,
                     self.obs["map"], self.obs["searched"], self.obs["time"], self._cells)

    # --- boundary checks --------------------------------------------------------
    def _check_world_ids(self, world_ids) -> np.ndarray:
        ids = np.asarray(world_ids)
        if ids.shape != (self.num_envs,) or not np.issubdtype(ids.dtype, np.integer):
            raise AutosearchError(f"world_ids must be {self.num_envs} integers, got shape {ids.shape} of {ids.dtype}")
        if ids.min() < 0 or ids.max() >= len(self.store):
            raise AutosearchError(f"world_ids must lie in 0..{len(self.store) - 1}")
        return ids.astype(np.int64).copy()

    def _check_starts(self, mask: np.ndarray) -> None:
        """Refuse a ``next_start`` of a masked env that is not finite, lies outside its
        world's grid or leaves the robot disc overlapping a wall."""
        s = self.store.arrays
        radius = self.config.robot_radius
        for i in np.flatnonzero(mask & ~np.isnan(self.next_start[:, 0])):
            x, y, yaw = self.next_start[i]
            w = int(self.next_world[i])
            name = self.store.names[w]
            if not np.isfinite(self.next_start[i]).all():
                raise AutosearchError(f"next_start of env {i} is ({x}, {y}, {yaw}): give finite x, y and yaw "
                                      "(or NaN for the default start)")
            res = s.res[w]
            gx, gy = (x - s.origin[w, 0]) / res, (y - s.origin[w, 1]) / res
            if not (0 <= gx < s.cols[w] and 0 <= gy < s.rows[w]):
                raise AutosearchError(f"next_start of env {i} ({x:.2f}, {y:.2f}) lies outside world {name!r}: "
                                      "give a point inside its grid")
            if disc_collides(s.walls, s.walls_offset[w], s.rows[w], s.cols[w], gx, gy, radius / res):
                raise AutosearchError(f"next_start of env {i} ({x:.2f}, {y:.2f}) on world {name!r} puts the robot "
                                      f"(radius {radius} m) inside or against a wall: give a free point")

    def _load_actions(self, actions) -> None:
        a = np.asarray(actions)
        n = self.num_envs
        if self.config.discrete_actions:
            if a.shape not in ((n,), (n, 1)) or not np.issubdtype(a.dtype, np.integer):
                raise AutosearchError(f"discrete actions must be {n} integers in 0..6, got shape {a.shape} of {a.dtype}")
            a = a.reshape(n)
            if a.min() < 0 or a.max() >= len(DISCRETE_ACTIONS):
                raise AutosearchError(f"discrete actions must lie in 0..{len(DISCRETE_ACTIONS) - 1}")
            np.take(DISCRETE_ACTIONS, a, axis=0, out=self._act)
            np.clip(self._act, self._limits[0], self._limits[1], out=self._act)
            return
        if a.shape != (n, 2) or not np.issubdtype(a.dtype, np.floating):
            raise AutosearchError(f"actions must be a float array of shape ({n}, 2) = (v, w), got shape {a.shape} of {a.dtype}")
        if a.dtype not in (np.float32, np.float64):
            a = a.astype(np.float64)  # float16 or long double: numba takes neither
        if not kernels.clip_actions(a, self._act, self._limits):
            raise AutosearchError("actions contain NaN or infinity")

    # --- stepping -----------------------------------------------------------------
    def observe(self) -> dict[str, np.ndarray]:
        """Refresh the crops and elapsed time of the active envs from their current
        state (after a caller changed it, e.g. ``stagger``; ``step`` and ``reset`` do
        this themselves) and return the observations (``obs``)."""
        c = self.config
        if c.crop_size > 0:
            kernels.observe(np.flatnonzero(self.active), self.env_state, self.store.arrays, self.planes, self.crops)
        else:
            np.divide(self.t, c.max_steps, out=self.obs["time"][:, 0], casting="unsafe")
        return self.obs

    def reset(self) -> dict[str, np.ndarray]:
        """Start a new episode in every env (the reset hook chooses their worlds and
        starts first, as for every reset); return the observations."""
        self.done[:] = False
        return self.reset_envs(self._all)

    def reset_envs(self, mask: np.ndarray) -> dict[str, np.ndarray]:
        """Start a new episode in the envs where ``mask`` (bool (N,)) is set, calling the
        reset hook for them first (for callers that step with ``autoreset=False`` and
        keep each episode's final observation); return the observations."""
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (self.num_envs,):
            raise AutosearchError(f"mask must be {self.num_envs} booleans, got shape {mask.shape}")
        self._reset_envs(mask, False)
        return self.observe()

    def _reset_envs(self, mask: np.ndarray, observe_them: bool) -> None:
        """``reset_envs`` without the observation of all active envs: with
        ``observe_them``, the kernel writes the crops of the envs it resets."""
        if mask.any():
            if self.reset_hook is not None:
                self.reset_hook(np.flatnonzero(mask), self)
                self.next_world = self._check_world_ids(self.next_world)
            mask = mask & self.active
            self._check_starts(mask)
            kernels.reset_envs(np.flatnonzero(mask), self.next_world, self.next_start, self.env_state, self.store.arrays,
                               self.store.starts, self._params, self._beams, self.planes, self.obs["lidar"],
                               self.obs["last_action"], self._slopes, self.crops, observe_them, self.store.artifacts,
                               self.sightings, self._has_artifacts)
            self.next_start[mask] = np.nan

    def step(self, actions) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict]:
        """Advance every active env one step.

        Args:
            actions: float (N, 2) of (v m/s, w rad/s), clipped to the limits; or with
                discrete actions, int (N,) indices into ``DISCRETE_ACTIONS``.

        Returns:
            (obs, reward float32 (N,), terminated bool (N,), truncated bool (N,), info)
            where info["done"] marks the envs whose episode ended this step (with
            autoreset they have already been reset: obs is their new episode's first)
            and info["episode"] (N, 9) holds those episodes' ``EPISODE_FIELDS``.
        """
        self._load_actions(actions)
        # One pass over the batch: the step kernel also finds the artifacts, observes the
        # crops and, where no reset hook has to choose first and no start was set by
        # hand (whose checks raise here), restarts finished envs. Otherwise those reset
        # after the hook, in a second pass over them alone.
        crops = self.config.crop_size > 0
        restart = self.autoreset and self.reset_hook is None and bool(np.isnan(self.next_start[:, 0]).all())
        stepped = np.flatnonzero(self.active)
        kernels.step_envs(
            stepped, self._act, self.env_state, self.store.arrays, self.store.reachable_m2, self._params, self._beams,
            self.planes, self.obs["lidar"], self.obs["last_action"], self._slopes,
            StepOut(self.reward, self.terminated, self.truncated, self.done, self.episode), self.crops, crops,
            self.autoreset, restart, self.next_world, self.next_start, self.store.starts, self.store.artifacts,
            self.sightings, self._has_artifacts,
        )
        resets = self.autoreset and not restart and self.done.any()
        if resets:
            self._reset_envs(self.done, crops)
        # without crops, the elapsed time of every env; after a reset hook, which may
        # have changed which envs are active, the crops of them all
        if not crops or (resets and not np.array_equal(stepped, np.flatnonzero(self.active))):
            self.observe()
        return self.obs, self.reward, self.terminated, self.truncated, {"done": self.done, "episode": self.episode}

    def stagger(self, start_steps) -> None:
        """Begin the current episodes at ``start_steps`` (int (N,), in [0, max_steps))
        instead of 0, so that the envs of a trainer do not all finish together: each
        such episode lasts ``max_steps - start_step`` steps, sees the elapsed-time
        observation from ``start_step / max_steps`` and reports its duration and
        ``start_step``. Later episodes begin at 0. Call right after ``reset()``."""
        s = np.asarray(start_steps)
        if s.shape != (self.num_envs,) or not np.issubdtype(s.dtype, np.integer):
            raise AutosearchError(f"start_steps must be {self.num_envs} integers, got shape {s.shape} of {s.dtype}")
        if s.min() < 0 or s.max() >= self.config.max_steps:
            raise AutosearchError(f"start_steps must lie in 0..{self.config.max_steps - 1}")
        if self.t.any():
            raise AutosearchError("stagger() must come right after reset(), before any step")
        self.t[:] = s
        self.t_start[:] = s
        # artifacts in view at the reset were seen at the episode's first step
        self.artifact_step[:] = np.where(self.artifact_step != NOT_FOUND, s[:, None], NOT_FOUND)
        self.observe()

    # --- inspection (renderers, tests) ---------------------------------------------
    def layer(self, env: int, which: str) -> np.ndarray:
        """Env ``env``'s layer on its current world as a (H, W) array: ``searched`` (bool)
        or ``map`` (uint8 codes ``MAP_UNKNOWN``/``MAP_FREE``/``MAP_OCCUPIED``)."""
        w = self.world[env]
        rows, cols = int(self.store.rows[w]), int(self.store.cols[w])
        if which == "searched":
            return unpack_plane(self.searched[env], rows, cols)
        if which == "map":
            known = unpack_plane(self.known[env], rows, cols)
            occ = unpack_plane(self.occupied[env], rows, cols)
            return np.where(known, np.where(occ, 2, 1), 0).astype(np.uint8)
        raise ValueError(f"unknown layer {which!r}")

    @property
    def bytes_per_env(self) -> int:
        """Memory of one env's state and observation buffers."""
        per = self.known.nbytes + self.occupied.nbytes + self.searched.nbytes + self.touched.nbytes
        per += sum(a.nbytes for a in self.obs.values()) + self.pose.nbytes + self.episode.nbytes
        per += self.world.nbytes + self.t.nbytes + self.t_start.nbytes + self.searched_cells.nbytes
        per += self.path_m.nbytes + self.rng.nbytes + self._slopes.nbytes + self._act.nbytes
        per += self.artifact_step.nbytes + self.artifacts_found.nbytes + self.artifacts_new.nbytes
        return math.ceil(per / self.num_envs)
