"""Record one episode for drawing (``autosearch view``) through the rollout driver."""

from __future__ import annotations

import numpy as np

from toolkit.rollout.driver import EpisodeEnd, Observer, run_episodes
from toolkit.sim.batch import BatchSim
from toolkit.sim.render import Recording
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.world import World


class FrameRecorder(Observer):
    """Poses, scans and rewards of slot 0 every step; its searched layer and the
    policy's overlays every ``every`` steps and at the end."""

    def __init__(self, every: int):
        self.every = every
        self.poses, self.lidar, self.rewards = [], [], []
        self.snaps, self.snap_steps, self.overlays = [], [], []
        self.terminated = False

    def _snap(self, sim: BatchSim) -> None:
        self.snaps.append(sim.layer(0, "searched"))
        self.snap_steps.append(int(sim.t[0]))
        self.overlays.append(self.policy.overlays(0, sim))

    def bind(self, sim: BatchSim, policy) -> None:
        self.policy = policy

    def _pose(self, obs, sim: BatchSim) -> None:
        self.poses.append(sim.pose[0].copy())
        self.lidar.append(obs["lidar"][0] * sim.config.lidar_range)

    def started(self, slots, episodes, obs, sim: BatchSim) -> None:
        self._pose(obs, sim)
        self._snap(sim)

    def stepped(self, t_before, actions, obs, sim: BatchSim) -> None:
        self.rewards.append(sim.reward[0])
        self._pose(obs, sim)
        if sim.t[0] % self.every == 0 or sim.done[0]:
            self._snap(sim)

    def finished(self, ends: list[EpisodeEnd], obs, sim: BatchSim) -> None:
        self.terminated = ends[0].terminated


def record_episode(world: World, cfg, episode: int = 0, steps: int | None = None, every: int = 1) -> Recording:
    """Episode ``episode`` of ``cfg`` (a RolloutConfig: method, seed, sim) on ``world``
    alone, for at most ``steps`` steps; the same episode ``eval`` runs as episode
    ``episode`` of a one-world run."""
    rec = FrameRecorder(every)
    sim = run_episodes(WorldBank([world]), cfg.sim, [episode], cfg.seed, 1, cfg=cfg, observers=[rec],
                       step_limit=steps).sim
    if rec.snap_steps[-1] != int(sim.t[0]):  # stopped by the step limit
        rec._snap(sim)
    return Recording(world, cfg.sim, np.array(rec.poses), np.array(rec.lidar, np.float32), np.array(rec.snaps),
                     np.array(rec.snap_steps), np.array(rec.rewards, np.float32), rec.terminated, rec.overlays)
