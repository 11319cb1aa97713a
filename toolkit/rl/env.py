"""``SearchVecEnv``: the batched simulator as an rsl-rl ``VecEnv``.

Observations: the policy groups of ``toolkit.sim.observation`` (``lidar``, ``crops``,
``state``) in a TensorDict, batch first, float32, never the ground truth; with a
frontier guide (``toolkit.frontier.guide``) its values end ``state``.

Actions: continuous [N, 2] in the policy's range [-1, 1] (values outside are clipped),
mapped to v = v_min + (a0 + 1) / 2 (v_max - v_min) and w = a1 w_max; discrete [N, 1],
the index of one of RobLearn's 7 actions. Reward: the simulator's (newly searched m² /
dt, or the collision penalty) plus ``artifact_bonus`` per artifact found that step, times
``reward_scale``. With ``safety`` the actions pass the LiDAR safety stop first (it sees
the scan the policy saw; with a guide, the stop with the guide's way through narrow
doorways, ``toolkit.frontier.passage``). ``dones`` = collision or time limit;
``extras["time_outs"]`` marks the time limit (PPO bootstraps on it); ``extras["log"]``
holds per-field tensors of the episodes that just finished. ``parts`` sums the seconds
of the simulator and, where there is one, of the guide with the safety stop
(``toolkit.rl.step_parts``).

Two preallocated TensorDicts are filled in turn: rsl-rl keeps a reference to the
observation it acted on until after the next ``step``, so returning one buffer twice
would store the next observation in its place. Finished episodes' records are kept in
``finished`` (drained by the trainer) for episodes.csv and the curriculum.
"""

from __future__ import annotations

from time import perf_counter

import numpy as np
import torch
from tensordict import TensorDict

from toolkit.frontier.guide import DIM, FrontierGuide
from toolkit.frontier.passage import safety_stop
from toolkit.rl.step_parts import GUIDE, SIMULATOR, StepParts
from toolkit.sim import observation
from toolkit.sim.batch import EPISODE_FIELDS, BatchSim

_EP = {name: k for k, name in enumerate(EPISODE_FIELDS)}


def observation_buffer(config, num_envs: int, device: str = "cpu", guide_dim: int = 0) -> TensorDict:
    """Preallocated observation groups (``toolkit.sim.observation``) for ``num_envs``
    envs of simulator ``config`` (``guide_dim``: the guide's values at the end of
    ``state``)."""
    shapes = observation.group_shapes(config, guide_dim)
    return TensorDict({g: torch.zeros(num_envs, *shape) for g, shape in shapes.items()}, batch_size=[num_envs],
                      device=device)


class GroupWriter:
    """Writes the simulator's observations into a TensorDict of observation groups:
    on the CPU straight into the tensors' memory, elsewhere through numpy buffers and
    one copy per group."""

    def __init__(self, td: TensorDict):
        self.td = td
        self.cpu = td.device is None or td.device.type == "cpu"
        self._arrays = {g: td[g].numpy() if self.cpu else np.zeros(td[g].shape, np.float32) for g in td.keys()}

    def __call__(self, obs: dict[str, np.ndarray], guide: np.ndarray | None = None) -> TensorDict:
        observation.write_groups(obs, self._arrays, guide)
        if not self.cpu:
            for g, a in self._arrays.items():
                self.td[g].copy_(torch.from_numpy(a))
        return self.td


def policy_to_sim(actions: np.ndarray, config, out: np.ndarray | None = None) -> np.ndarray:
    """Policy actions in [-1, 1]² (clipped) as the simulator's (v, w); discrete: the
    index array. ``out`` (N, 2) float64 is reused if given."""
    if config.discrete_actions:
        return np.clip(np.rint(actions.reshape(-1)), 0, 6).astype(np.int64)
    out = np.empty((actions.shape[0], 2)) if out is None else out
    np.clip(actions, -1.0, 1.0, out=out, casting="unsafe")
    out[:, 0] = config.v_min + (out[:, 0] + 1.0) * ((config.v_max - config.v_min) / 2)
    out[:, 1] *= config.w_max
    return out


def sim_to_policy(actions: np.ndarray, config) -> np.ndarray:
    """Simulator (v, w) float (N, 2) as policy actions in [-1, 1]² (the inverse of
    ``policy_to_sim`` inside the limits)."""
    a = np.asarray(actions, np.float64)
    span = max(config.v_max - config.v_min, 1e-12)
    return np.stack([2 * (a[:, 0] - config.v_min) / span - 1, a[:, 1] / config.w_max], axis=1)


def finished_episodes(sim: BatchSim, info: dict, ids: np.ndarray) -> tuple[list[dict], dict[str, torch.Tensor]]:
    """The records (the trainer's, for episodes.csv and the curriculum) and rsl-rl's
    per-field log tensors of the episodes of ``ids`` that ended at the step that gave
    ``info``."""
    ep = info["episode"][ids]
    c = sim.config
    steps = np.rint(ep[:, _EP["duration_s"]] / c.dt).astype(np.int64)
    # over the whole budget; a staggered first episode had less of it
    rate = ep[:, _EP["searched_m2"]] / ((c.max_steps - ep[:, _EP["start_step"]]) * c.dt)
    records = [{
        "env": int(i), "world": int(ep[j, _EP["world"]]), "searched_m2": float(ep[j, _EP["searched_m2"]]),
        "coverage": float(ep[j, _EP["coverage"]]), "search_speed": float(ep[j, _EP["search_speed"]]),
        "search_rate": float(rate[j]), "collision": bool(ep[j, _EP["collisions"]]), "steps": int(steps[j]),
        "full": ep[j, _EP["start_step"]] == 0, "artifacts_found": int(ep[j, _EP["artifacts_found"]]),
    } for j, i in enumerate(ids)]
    log = {
        "search_speed": torch.from_numpy(ep[:, _EP["search_speed"]].astype(np.float32)),
        "search_rate": torch.from_numpy(rate.astype(np.float32)),
        "searched_m2": torch.from_numpy(ep[:, _EP["searched_m2"]].astype(np.float32)),
        "coverage": torch.from_numpy(ep[:, _EP["coverage"]].astype(np.float32)),
        "collision": torch.from_numpy(ep[:, _EP["collisions"]].astype(np.float32)),
        "length_s": torch.from_numpy(ep[:, _EP["duration_s"]].astype(np.float32)),
        "artifacts_found": torch.from_numpy(ep[:, _EP["artifacts_found"]].astype(np.float32)),
    }
    return records, log


class SearchVecEnv:
    """rsl-rl environment over ``sim`` (created with ``autoreset=True``).

    Args:
        sim: the simulator; its reset hook (e.g. a curriculum) chooses worlds.
        reward_scale: factor on the simulator's reward.
        device: where observations and rewards go (the simulator stays on the CPU).
        cfg: what ``env.cfg`` reports to rsl-rl's logger (the resolved settings).
        artifact_bonus: reward per artifact found in a step (0: area alone).
        guide: a ``FrontierGuide`` over ``sim`` whose values end the ``state`` group.
    """

    def __init__(self, sim: BatchSim, reward_scale: float = 1.0, device: str = "cpu", cfg: dict | None = None,
                 safety: bool = False, artifact_bonus: float = 0.0, guide: FrontierGuide | None = None):
        if not sim.autoreset:
            raise ValueError("SearchVecEnv needs a BatchSim with autoreset=True")
        self.sim = sim
        self.num_envs = sim.num_envs
        self.discrete = sim.config.discrete_actions
        self.num_actions = 1 if self.discrete else 2
        self.max_episode_length = sim.config.max_steps
        self.sim_steps_per_step = 1
        self.device = device
        self.cfg = cfg or {}
        self.reward_scale = float(reward_scale)
        self.artifact_bonus = float(artifact_bonus)
        n = sim.num_envs
        self.guide = guide
        g = DIM if guide is not None else 0
        self._writers = tuple(GroupWriter(observation_buffer(sim.config, n, device, g)) for _ in range(2))
        self._next = 0
        self._rewards = torch.zeros(n, device=device)
        self._dones = torch.zeros(n, dtype=torch.long, device=device)
        self._time_outs = torch.zeros(n, dtype=torch.bool, device=device)
        self._act = np.zeros((n, 2), np.float64)
        self.episode_length_buf = torch.from_numpy(sim.t)  # a view: it follows the simulator
        self.safety = safety_stop(sim, guide) if safety and not self.discrete else None
        self.finished: list[dict] = []
        self.parts = StepParts(SIMULATOR, *([GUIDE] if guide is not None or self.safety is not None else []))
        self._all = np.arange(n)
        self._obs = self._fill(sim.reset(), self._all)

    def _fill(self, obs: dict[str, np.ndarray], begun: np.ndarray | None = None) -> TensorDict:
        """Copy the simulator's observations (and the guide's, after ``begun`` envs
        began episodes) into the next buffer and return it."""
        write = self._writers[self._next]
        self._next = 1 - self._next
        guide = None
        if self.safety is not None and begun is not None and len(begun):
            self.safety.begin_episodes(begun)
        if self.guide is not None:
            t0 = perf_counter()
            if begun is not None and len(begun):
                self.guide.begin_episodes(begun)
            guide = self.guide.observe(self.sim)
            self.parts.add(GUIDE, perf_counter() - t0)
        return write(obs, guide)

    def get_observations(self) -> TensorDict:
        return self._obs

    def restart_observations(self) -> TensorDict:
        """Observe again (after the simulator's state was changed, e.g. ``stagger``)."""
        self._obs = self._fill(self.sim.observe(), self._all)
        return self._obs

    def to_sim_actions(self, actions: torch.Tensor) -> np.ndarray:
        """The policy's actions as the simulator's: (v, w) float (N, 2) or int (N,)."""
        return policy_to_sim(actions.detach().to("cpu").numpy(), self.sim.config, self._act)

    def step(self, actions: torch.Tensor):
        sim = self.sim
        act = self.to_sim_actions(actions)
        t0 = perf_counter()
        if self.safety is not None:
            act = self.safety(sim.obs["lidar"], act)
        t1 = perf_counter()
        obs, reward, terminated, truncated, info = sim.step(act)
        self.parts.add(SIMULATOR, perf_counter() - t1)
        if self.safety is not None:
            self.parts.add(GUIDE, t1 - t0)
        self._obs = self._fill(obs, np.flatnonzero(info["done"]))
        self._rewards.copy_(torch.from_numpy(reward))
        if self.artifact_bonus:
            self._rewards.add_(torch.from_numpy(sim.artifacts_new), alpha=self.artifact_bonus)
        self._rewards.mul_(self.reward_scale)
        done = info["done"]
        self._dones.copy_(torch.from_numpy(done))
        self._time_outs.copy_(torch.from_numpy(truncated))
        extras = {"time_outs": self._time_outs}
        if done.any():
            records, extras["log"] = finished_episodes(sim, info, np.flatnonzero(done))
            self.finished += records
        return self._obs, self._rewards, self._dones, extras
