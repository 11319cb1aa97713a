"""A Gymnasium vector-env view of the simulator, for RL libraries other than rsl-rl.

``SearchVectorEnv(worlds, config, num_envs, seed)`` is a ``gymnasium.vector.VectorEnv``
whose spaces equal the rollout datasets' (``toolkit.dataset.schema``): a Dict of
``lidar`` (float32, [0, 1]), ``map`` (uint8 codes 0 unknown / 1 free / 2 occupied),
``searched`` (uint8 0 / 1; with ``crop_pooling`` the searched share x 200),
``last_action`` and ``time`` (float32); actions (v m/s,
w rad/s) float32, or a Discrete(7) index. So a policy trained here on these
observations reads datasets collected by ``autosearch collect`` unchanged.

Autoreset mode ``SAME_STEP``: an env whose episode ended this step is reset at once;
the returned observation is its new episode's first, and ``infos["final_obs"]`` /
``infos["final_info"]`` hold the final one (with the episode's statistics) where
``infos["_final_obs"]`` is set. Episodes take their worlds round-robin (env i starts
on world i mod W); a ``reset_hook`` (see ``BatchSim``) may choose otherwise.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from toolkit.dataset import schema
from toolkit.sim import observation
from toolkit.sim.batch import EPISODE_FIELDS, BatchSim
from toolkit.sim.config import SimConfig


def gym_space(space: dict[str, Any]) -> gym.Space:
    """A gymnasium space from the schema's JSON form."""
    if space["type"] == "Dict":
        return gym.spaces.Dict({k: gym_space(v) for k, v in space["subspaces"].items()})
    if space["type"] == "Discrete":
        return gym.spaces.Discrete(space["n"], start=space["start"])
    dtype, shape, low, high = schema.space_arrays(space)
    return gym.spaces.Box(low=low, high=high, shape=shape, dtype=dtype)


class SearchVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` search envs over ``worlds`` (a WorldBank or list of World)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, worlds, config: SimConfig | None = None, num_envs: int = 1, seed: int = 0, reset_hook=None):
        self.config = config = config or SimConfig()
        self.sim = BatchSim(worlds, config, num_envs=num_envs, seed=seed, reset_hook=reset_hook, autoreset=False)
        self.num_envs = num_envs
        self.single_observation_space = gym_space(schema.observation_space(config))
        self.single_action_space = gym_space(schema.action_space(config))
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

    def _encode(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return observation.encode(obs, levels=observation.crop_levels(self.config.crop_pooling))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:  # new per-env streams
            from toolkit.sim.rng import env_states

            self.sim.rng[:] = env_states(seed, self.num_envs, self.sim.env_offset)
        return self._encode(self.sim.reset()), {}

    def step(self, actions):
        a = np.asarray(actions)
        if self.config.discrete_actions:
            a = a.astype(np.int64).reshape(self.num_envs)
        obs, reward, terminated, truncated, info = self.sim.step(a.astype(np.float64) if a.dtype.kind == "f" else a)
        done = info["done"].copy()
        infos: dict[str, Any] = {}
        out = self._encode(obs)
        if done.any():
            final = {k: v.copy() for k, v in out.items()}
            stats = {name: info["episode"][:, k].copy() for k, name in enumerate(EPISODE_FIELDS)}
            out = self._encode(self.sim.reset_envs(done))
            infos["final_obs"] = np.array([{k: v[i] for k, v in final.items()} if done[i] else None
                                           for i in range(self.num_envs)], dtype=object)
            infos["_final_obs"] = done
            infos["final_info"] = {"episode": stats, "_episode": done}
            infos["_final_info"] = done
        return out, reward.copy(), terminated.copy(), truncated.copy(), infos
