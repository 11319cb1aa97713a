"""``DecisionVecEnv``: the batched simulator as an rsl-rl ``VecEnv`` whose step is one
planning decision (``toolkit.rl.decisions``).

An action is, per env, the index of a candidate of the last observation (float
[N, 1]). A step hands every env its choice, then runs ``interval`` simulator steps of
the planner driving (a semi-MDP step of fixed length, so PPO's discount per decision
is the per-step discount to the power ``interval``: ``config.rsl_rl_config``). Reward:
the simulator's (newly searched m² / dt, or the collision penalty) summed over the
steps up to the episode's end, times ``reward_scale``; an env whose episode ends inside
a step begins its next one at once and drives it by the planner's own rule until the
next decision (those steps earn nothing here). ``dones`` = collision or time limit
inside the step; ``extras["time_outs"]`` marks the time limit. ``expert`` is the
planner's own choice at the last observation (the clone's target).
Finished episodes' records are kept in ``finished`` as ``SearchVecEnv`` keeps them;
``parts`` sums the seconds of the simulator, the driver and the candidates
(``toolkit.rl.step_parts``).
"""

from __future__ import annotations

from time import perf_counter

import numpy as np
import torch

from toolkit.rl.decisions import SelectorConfig, SelectorDriver
from toolkit.rl.env import finished_episodes
from toolkit.rl.step_parts import CANDIDATES, PLANNER, SIMULATOR, StepParts
from toolkit.sim.batch import BatchSim


class DecisionVecEnv:
    """rsl-rl environment of decisions over ``sim`` (created with ``autoreset=True``).

    Args:
        sim: the simulator; its reset hook (e.g. a curriculum) chooses worlds.
        selector: the planner and the decisions' settings.
        reward_scale: factor on the summed reward.
        device: where observations and rewards go (the simulator stays on the CPU).
        cfg: what ``env.cfg`` reports to rsl-rl's logger.
    """

    def __init__(self, sim: BatchSim, selector: SelectorConfig, reward_scale: float = 1.0, device: str = "cpu",
                 cfg: dict | None = None):
        if not sim.autoreset:
            raise ValueError("DecisionVecEnv needs a BatchSim with autoreset=True")
        self.sim = sim
        self.selector = selector
        self.num_envs = n = sim.num_envs
        self.num_actions = 1
        self.sim_steps_per_step = selector.interval
        self.max_episode_length = -(-sim.config.max_steps // selector.interval)
        self.device = device
        self.cfg = cfg or {}
        self.reward_scale = float(reward_scale)
        self.driver = SelectorDriver(sim, selector, device=device)
        self._rewards = torch.zeros(n, device=device)
        self._dones = torch.zeros(n, dtype=torch.long, device=device)
        self._time_outs = torch.zeros(n, dtype=torch.bool, device=device)
        self._reward = np.zeros(n)
        self._done = np.zeros(n, bool)
        self._trunc = np.zeros(n, bool)
        self._all = np.ones(n, bool)
        self.episode_length_buf = torch.zeros(n, dtype=torch.long)
        self.finished: list[dict] = []
        self.parts = StepParts(SIMULATOR, PLANNER, CANDIDATES)
        sim.reset()
        self.driver.begin_episodes(np.arange(n))
        self._obs = self.driver.observe(sim, self._all)

    def get_observations(self):
        return self._obs

    def restart_observations(self):
        """Observe again (after the simulator's state was changed, e.g. ``stagger``)."""
        self._obs = self.driver.observe(self.sim, self._all)
        return self._obs

    @property
    def expert(self) -> np.ndarray:
        """int64 (N,): the planner's own choice at the last observation."""
        return self.driver.last.expert

    def step(self, actions: torch.Tensor):
        sim, driver, parts = self.sim, self.driver, self.parts
        driver.choose(self._all, np.rint(actions.detach().to("cpu").numpy().reshape(-1)).astype(np.int64))
        reward, done, trunc = self._reward, self._done, self._trunc
        reward[:] = 0.0
        done[:] = False
        trunc[:] = False
        logs = []
        for _ in range(self.sim_steps_per_step):
            t0 = perf_counter()
            act = driver.act(sim)
            t1 = perf_counter()
            _, r, _, truncated, info = sim.step(act)
            parts.add(PLANNER, t1 - t0)
            parts.add(SIMULATOR, perf_counter() - t1)
            live = ~done
            reward[live] += r[live]
            ended = info["done"]
            trunc |= truncated & live
            if ended.any():
                ids = np.flatnonzero(ended)
                records, log = finished_episodes(sim, info, ids)
                self.finished += records
                logs.append(log)
                done |= ended
                driver.begin_episodes(ids)
        t0 = perf_counter()
        self._obs = driver.observe(sim, self._all)
        parts.add(CANDIDATES, perf_counter() - t0)
        self._rewards.copy_(torch.from_numpy(reward * self.reward_scale))
        self._dones.copy_(torch.from_numpy(done))
        self._time_outs.copy_(torch.from_numpy(trunc))
        self.episode_length_buf.copy_(torch.from_numpy(sim.t // self.sim_steps_per_step))
        extras = {"time_outs": self._time_outs}
        if logs:
            extras["log"] = {k: torch.cat([g[k] for g in logs]) for k in logs[0]}
        return self._obs, self._rewards, self._dones, extras
