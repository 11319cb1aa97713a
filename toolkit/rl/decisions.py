"""A frontier planner whose waypoints a learned selector chooses: the driver that the
decision-level training env and the ``ppo-frontier`` method share (settings:
``toolkit.rl.selector_config``).

Every ``interval`` steps the selector chooses the next waypoint among the planner's
candidates (``toolkit.frontier.decision``); the planner plans the path to it and its
follower drives. Between two decisions the planner keeps its own rules: it plans again
when the waypoint is reached, the path is blocked or a deadline passes, and then
chooses by its own score at ``alpha``. With ``interval`` the planner's
``replan_interval`` (10 steps = 5 s), a selector that always takes the planner's own
choice (``expert``) drives as the planner does, with its periodic plans on the
decisions' clock.

With ``driver: guide`` the planner is a frontier guide's and ``guide-follower``'s
controller drives its path (``toolkit.frontier.follower``): the expert is then
``guide-follower`` with the guide replanning every ``interval`` steps.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch
from tensordict import TensorDict

from toolkit.frontier import decision
from toolkit.frontier.config import FrontierConfig
from toolkit.frontier.follower import GuideFollower
from toolkit.frontier.guide import GuideConfig
from toolkit.frontier.policy import FrontierPolicy
from toolkit.rl.selector_config import (CANDIDATES, DECISION, DECISION_FEATURES, MASK, PRIVILEGED,
                                        PRIVILEGED_FEATURES, SelectorConfig)
from toolkit.sim.batch import BatchSim

def privileged_features(reachable_m2: np.ndarray, searched_m2: np.ndarray) -> np.ndarray:
    """``PRIVILEGED_FEATURES`` (float32 (N, 2)) of worlds with ``reachable_m2`` where
    ``searched_m2`` is searched."""
    reach = np.asarray(reachable_m2, np.float64)
    return np.stack([reach / 100.0, np.maximum(reach - searched_m2, 0.0) / 100.0], axis=-1).astype(np.float32)


class SelectorDriver:
    """The planner of ``cfg`` over ``sim`` with decisions laid open (module doc).

    ``observe`` fills one of two observation buffers in turn (rsl-rl keeps the one it
    acted on until after the next step) and returns it; ``choose`` hands the picks of
    the rows last observed to the planner; ``act`` is the planner's step.
    """

    def __init__(self, sim: BatchSim, cfg: SelectorConfig, frontier: FrontierConfig | None = None,
                 device: str = "cpu"):
        if not cfg.enabled:
            raise ValueError("SelectorDriver needs a selector method")
        self.cfg = cfg
        self.follower = None
        if cfg.driver == "guide":
            guide = GuideConfig(method=cfg.method, alpha=cfg.alpha, replan_interval=cfg.interval,
                                clearance=cfg.clearance)
            self.follower = GuideFollower(sim, guide, frontier)
            self.planner = self.follower.guide.planner
        else:
            planner_cfg = dataclasses.replace(frontier or FrontierConfig(), replan_interval=cfg.interval)
            self.planner = FrontierPolicy(sim, cfg.method, (cfg.alpha, cfg.alpha), planner_cfg)
        n = sim.num_envs
        self._dec = tuple(decision.allocate(n, cfg.candidates, cfg.far_utility) for _ in range(2))
        self._glob = tuple(np.zeros((n, len(DECISION_FEATURES)), np.float32) for _ in range(2))
        self._priv = tuple(np.zeros((n, len(PRIVILEGED_FEATURES)), np.float32) for _ in range(2))
        self._cpu = torch.device(device).type == "cpu"
        # on the CPU the groups are views of the kernel's arrays; elsewhere copies
        self._td = tuple(
            TensorDict({CANDIDATES: torch.from_numpy(d.feats), MASK: torch.from_numpy(d.mask),
                        DECISION: torch.from_numpy(g),
                        **({PRIVILEGED: torch.from_numpy(q)} if cfg.privileged_critic else {})},
                       batch_size=[n]).to(device)
            for d, g, q in zip(self._dec, self._glob, self._priv))
        self._next = 0
        self.last = self._dec[0]
        """The ``Decisions`` last observed."""
        self.last_global = self._glob[0]
        """float32 (N, G): their ``DECISION_FEATURES``."""

    def begin_episodes(self, env_ids: np.ndarray) -> None:
        ids = np.asarray(env_ids, np.int64)
        streams = np.zeros(len(ids), np.uint64)  # a fixed alpha draws nothing
        if self.follower is not None:
            self.follower.begin_episodes(ids, streams)
        else:
            self.planner.begin_episodes(ids, streams)

    def observe(self, sim: BatchSim, rows: np.ndarray) -> TensorDict:
        """The decisions of the envs of ``rows`` (bool (N,)) as observation groups."""
        j = self._next
        self._next = 1 - j
        dec, glob = self._dec[j], self._glob[j]
        decision.decide_rows(self.planner, sim, rows, dec, self.cfg.spacing, self.cfg.far_utility)
        res = sim.store.res[sim.world]
        glob[:, 0] = sim.t / sim.config.max_steps
        glob[:, 1] = sim.searched_cells * res * res / 100.0
        glob[:, 2] = np.log1p(dec.count) / 7.0
        glob[:, 3] = dec.count > self.cfg.candidates
        self.last, self.last_global = dec, glob
        td = self._td[j]
        groups = [(CANDIDATES, dec.feats), (MASK, dec.mask), (DECISION, glob)]
        if self.cfg.privileged_critic:
            priv = self._priv[j]
            priv[:] = privileged_features(sim.store.reachable_m2[sim.world], glob[:, 1] * 100.0)
            groups.append((PRIVILEGED, priv))
        if not self._cpu:
            for key, a in groups:
                td[key].copy_(torch.from_numpy(a))
        return td

    def choose(self, rows: np.ndarray, picks: np.ndarray) -> None:
        """The envs of ``rows`` go for their candidates ``picks`` (int (N,)) of the last
        observation."""
        picks = np.clip(np.asarray(picks, np.int64), 0, self.cfg.candidates - 1)
        decision.force(self.planner, self.last, rows, picks)

    def act(self, sim: BatchSim) -> np.ndarray:
        """(v, w) float (N, 2) of the driver on the sim's current state."""
        if self.follower is None:
            return self.planner.act(None, sim)
        return self.follower.act(sim.obs, sim)
