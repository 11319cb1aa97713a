"""The simulator as Gymnasium envs, for RL libraries other than rsl-rl.

- ``SearchVectorEnv``: ``num_envs`` robots stepped together (a ``gymnasium.vector.VectorEnv``),
  what ``gym.make_vec("autosearch/Search-v0", num_envs=N, ...)`` returns;
- ``SearchEnv``: one robot (a ``gymnasium.Env``), what ``gym.make("autosearch/Search-v0")``
  returns, for libraries that vectorise envs themselves (Stable-Baselines3, CleanRL).

Importing this module registers the id (``toolkit.gym_spec``, which also lists the
keyword settings: ``worlds``, ``world_names``, ``split``, ``sim``, ``seed``).

Observation: the rollout datasets' Dict space (``toolkit.dataset.schema``, the stored
codes of ``toolkit.sim.observation``): ``lidar`` (float32, [0, 1]), ``map`` (uint8 codes
0 unknown / 1 free / 2 occupied), ``searched`` (uint8 0 / 1; with ``crop_pooling`` the
searched share x 200), ``last_action`` and ``time`` (float32). Action: (v m/s, w rad/s)
float32, clipped to the speed limits, or a Discrete(7) index. Reward: newly searched m²
per second, the collision penalty on a collision. Terminated: a collision; truncated:
the time limit (``sim.max_steps``). A policy trained on these observations reads datasets
collected by ``autosearch collect`` unchanged, and the reverse.

Episodes are numbered as the rollout driver numbers them: the k-th episode begun since
``reset(seed=s)`` (or construction, with ``seed``) runs on world k mod W with stream k
of s, so an env of a dataset's settings reset with the dataset's seed replays its
episodes' starts. A ``reset_hook`` (see ``BatchSim``) may choose otherwise. The episode
statistics (``EPISODE_FIELDS``) of episodes that ended come in ``infos["search"]``
(vector: with the mask ``infos["_search"]``).

Vector autoreset modes (``autoreset_mode``, Gymnasium's ``AutoresetMode`` or its value):

- ``NEXT_STEP`` (the default, as in Gymnasium): the step after an episode ended resets
  that env (its action is ignored, reward 0, no flags) and returns its first observation;
  every Gymnasium vector wrapper accepts it;
- ``SAME_STEP``: reset at once, the returned observation is the new episode's first;
  ``infos["final_obs"]`` / ``infos["final_info"]`` hold the final ones where
  ``infos["_final_obs"]`` is set (Gymnasium's observation wrappers refuse this mode);
- ``DISABLED``: a finished env waits (not stepped) until ``reset(options={"reset_mask": m})``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from toolkit.dataset import schema
from toolkit.errors import AutosearchError
from toolkit.gym_spec import ENV_ID, env_config, register_envs
from toolkit.rollout.config import MAX_ENVS
from toolkit.rollout.driver import place_episode
from toolkit.sim import observation
from toolkit.sim.batch import EPISODE_FIELDS, BatchSim
from toolkit.sim.rng import env_states


def gym_space(space: dict[str, Any]) -> gym.Space:
    """A gymnasium space from the schema's JSON form."""
    if space["type"] == "Dict":
        return gym.spaces.Dict({k: gym_space(v) for k, v in space["subspaces"].items()})
    if space["type"] == "Discrete":
        return gym.spaces.Discrete(space["n"], start=space["start"])
    dtype, shape, low, high = schema.space_arrays(space)
    return gym.spaces.Box(low=low, high=high, shape=shape, dtype=dtype)


class _Episodes:
    """The reset hook that numbers episodes as the rollout driver does."""

    def __init__(self, seed: int):
        self.restart(seed)

    def restart(self, seed: int) -> None:
        self.seed, self.next = int(seed), 0

    def __call__(self, env_ids: np.ndarray, sim: BatchSim) -> None:
        for i in env_ids:
            place_episode(sim, int(i), self.next, self.seed)
            self.next += 1


class _SimEnv:
    """What both envs share: the settings, the simulator, spaces and encoding."""

    def _build(self, worlds, sim, world_names, split, seed, num_envs: int, reset_hook, settings: dict) -> None:
        if settings.pop("render_mode", None) is not None:  # libraries pass render_mode=None
            raise AutosearchError(f"{ENV_ID}: the vector env does not render: leave render_mode out (gym.make's "
                                  "single env renders rgb_array frames; 'autosearch view' draws episodes)")
        cfg, given = env_config(worlds, world_names=world_names, split=split, sim=sim, seed=seed, **settings)
        if given is not None and (world_names or split):
            raise AutosearchError(f"{ENV_ID}: world_names and split choose worlds of a bank file; with worlds given "
                                  "as World objects, pass the ones to use")
        self.settings = cfg
        self.config = cfg.sim
        self._episodes = _Episodes(cfg.seed)
        self.worlds = given if given is not None else cfg.load_worlds()
        self.sim = BatchSim(self.worlds, cfg.sim, num_envs=num_envs, seed=cfg.seed,
                            reset_hook=reset_hook or self._episodes, autoreset=False)
        self._space = gym_space(schema.observation_space(cfg.sim)), gym_space(schema.action_space(cfg.sim))

    def _reseed(self, seed: int | None) -> None:
        if seed is None:
            return
        if self.sim.reset_hook is self._episodes:
            self._episodes.restart(seed)
        else:  # the caller's hook chooses the worlds: new per-env streams
            self.sim.rng[:] = env_states(seed, self.sim.num_envs, self.sim.env_offset)

    def _encode(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return observation.encode(obs, levels=observation.crop_levels(self.config.crop_pooling))

    def _actions(self, actions) -> np.ndarray:
        a = np.asarray(actions)
        n = self.sim.num_envs
        if self.config.discrete_actions:
            return a.astype(np.int64).reshape(n)
        return a.astype(np.float64).reshape(n, 2)

    def _stats(self, info: dict, done: np.ndarray) -> dict[str, np.ndarray]:
        return {name: np.where(done, info["episode"][:, k], 0.0) for k, name in enumerate(EPISODE_FIELDS)}


class SearchVectorEnv(_SimEnv, gym.vector.VectorEnv):
    """``num_envs`` search envs.

    Args:
        worlds: a world bank file (see ``toolkit.gym_spec.EnvConfig``), or a WorldBank
            or list of World used as given.
        sim: a ``SimConfig`` or a mapping of its settings.
        num_envs: robots stepped together.
        seed: seed of the episodes' streams (until ``reset(seed=...)``).
        reset_hook: chooses each new episode's world and start (see ``BatchSim``).
        autoreset_mode: ``NEXT_STEP`` (default), ``SAME_STEP`` or ``DISABLED``.
        world_names, split: which worlds of a bank file.

    Other keywords are refused, naming the known settings.
    """

    def __init__(self, worlds=None, sim=None, num_envs: int = 1, seed: int | None = None, reset_hook=None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, world_names=None, split=None,
                 **settings):
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise AutosearchError(f"{ENV_ID} autoreset_mode {autoreset_mode!r}: use one of "
                                  f"{', '.join(m.value for m in AutoresetMode)}") from None
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or not 1 <= num_envs <= MAX_ENVS:
            raise AutosearchError(f"{ENV_ID} num_envs must be an integer from 1 to {MAX_ENVS:,}, got {num_envs!r}")
        num_envs = int(num_envs)
        self._build(worlds, sim, world_names, split, seed, num_envs, reset_hook, settings)
        self.autoreset_mode = mode
        self.metadata = {"autoreset_mode": mode, "render_modes": []}
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = self._space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._ended = np.zeros(num_envs, bool)
        """Envs whose episode ended and that have not been reset yet."""
        self._begun = False
        """``reset`` was called: the envs hold episodes."""

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._reseed(seed)
        mask = (options or {}).get("reset_mask")
        if mask is None:
            self._begun = True
            self._ended[:] = False
            return self._encode(self.sim.reset()), {}
        mask = np.asarray(mask, bool)
        self._ended &= ~mask
        return self._encode(self.sim.reset_envs(mask)), {}

    def step(self, actions):
        if not self._begun:
            raise gym.error.ResetNeeded("call reset() before step(): the envs hold no episode yet")
        sim, ended = self.sim, self._ended
        sim.active[:] = ~ended  # a finished env waits for its reset
        obs, reward, terminated, truncated, info = sim.step(self._actions(actions))
        sim.active[:] = True
        done = info["done"] & ~ended
        reward = np.where(ended, np.float32(0), reward)
        terminated, truncated = terminated & ~ended, truncated & ~ended
        infos: dict[str, Any] = {}
        if done.any():
            infos["search"], infos["_search"] = self._stats(info, done), done
        out = self._encode(obs)
        if self.autoreset_mode is AutoresetMode.SAME_STEP:
            if done.any():
                infos["final_obs"] = np.array([{k: v[i] for k, v in out.items()} if done[i] else None
                                               for i in range(self.num_envs)], dtype=object)
                infos["_final_obs"] = done
                infos["final_info"] = {"search": infos["search"], "_search": done}
                infos["_final_info"] = done
                out = self._encode(sim.reset_envs(done))
        elif self.autoreset_mode is AutoresetMode.NEXT_STEP:
            if ended.any():
                out = self._encode(sim.reset_envs(ended))
            self._ended = done
        else:
            self._ended = ended | done
        return out, reward, terminated, truncated, infos


class SearchEnv(_SimEnv, gym.Env):
    """One search env (the arguments of ``SearchVectorEnv``, one robot, no autoreset:
    call ``reset`` after an episode ends)."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, worlds=None, sim=None, seed: int | None = None, reset_hook=None, world_names=None, split=None,
                 render_mode: str | None = None, **settings):
        if render_mode not in (None, "rgb_array"):
            raise AutosearchError(f"{ENV_ID} render_mode {render_mode!r}: use rgb_array (or leave it out)")
        self._build(worlds, sim, world_names, split, seed, 1, reset_hook, settings)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.config.dt}
        self.observation_space, self.action_space = self._space
        self._ended = True

    def render(self):
        """With ``render_mode="rgb_array"``: uint8 (H, W, 3), the world, the searched
        cells, the robot and its last scan (as ``autosearch view`` draws them)."""
        if self.render_mode is None:
            return None
        from toolkit.sim.render import compose_frame

        sim, c = self.sim, self.config
        beams = 2 * np.pi * np.arange(c.lidar_beams) / c.lidar_beams
        return compose_frame(self.worlds[int(sim.world[0])], sim.layer(0, "searched"), sim.pose[0].tolist(),
                             sim.obs["lidar"][0] * c.lidar_range, beams, robot_radius=c.robot_radius)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._reseed(seed)
        self._ended = False
        return self._first(self.sim.reset()), {}

    def step(self, action):
        if self._ended:
            raise gym.error.ResetNeeded("the episode has ended: call reset() before step()")
        obs, reward, terminated, truncated, info = self.sim.step(self._actions(action))
        infos = {}
        if info["done"][0]:
            self._ended = True
            infos["search"] = {k: float(v[0]) for k, v in self._stats(info, info["done"]).items()}
        return self._first(obs), float(reward[0]), bool(terminated[0]), bool(truncated[0]), infos

    def _first(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {k: v[0] for k, v in self._encode(obs).items()}


register_envs()
