"""Record one env's episode (poses, scans, searched layer snapshots) for rendering."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.sim.policies import Policy
from toolkit.worldgen.world import World


@dataclasses.dataclass
class Recording:
    """An episode of env 0 on ``world``.

    Attributes:
        poses: float64 (T + 1, 3) pose after reset and after each step.
        lidar_m: float32 (T + 1, beams) ranges in metres.
        searched: bool (F, H, W) searched layer at the steps in ``frame_steps``.
        frame_steps: int (F,) step index of each snapshot (0 = after reset).
        rewards: float32 (T,).
        terminated: whether the episode ended in a collision.
        overlays: per snapshot, what the policy wants drawn (e.g. a planner's waypoint
            and path), as lists of ``render.Overlay``-like (xy, colour, points) tuples.
    """

    world: World
    config: SimConfig
    poses: np.ndarray
    lidar_m: np.ndarray
    searched: np.ndarray
    frame_steps: np.ndarray
    rewards: np.ndarray
    terminated: bool
    overlays: list = dataclasses.field(default_factory=list)

    @property
    def beam_angles(self) -> np.ndarray:
        b = self.config.lidar_beams
        return 2 * np.pi * np.arange(b) / b

    @property
    def searched_m2(self) -> float:
        return float(self.searched[-1].sum()) * self.world.resolution**2


def _overlay(policy, sim: BatchSim) -> list:
    if not hasattr(policy, "waypoint_xy"):
        return []
    waypoint, path = policy.waypoint_xy(0, sim)
    return [(path, (255, 140, 0), False), (waypoint, (0, 160, 255), True)]


def record_episode(world: World, config: SimConfig, make_policy: Callable[[BatchSim], Policy], steps: int | None = None,
                   every: int = 1, seed: int = 0) -> Recording:
    """Run ``make_policy(sim)`` on one env until the episode ends or ``steps`` steps
    pass, snapshotting the searched layer (and the policy's overlays) every ``every``
    steps and at the end."""
    steps = config.max_steps if steps is None else min(steps, config.max_steps)
    sim = BatchSim([world], config, num_envs=1, seed=seed, autoreset=False)
    policy = make_policy(sim)
    obs = sim.reset()
    poses, lidar, rewards = [sim.pose[0].copy()], [obs["lidar"][0] * config.lidar_range], []
    snaps, snap_steps, overlays = [sim.layer(0, "searched")], [0], [[]]
    terminated = False
    for t in range(1, steps + 1):
        obs, r, term, trunc, info = sim.step(policy(obs, sim))
        rewards.append(r[0])
        poses.append(sim.pose[0].copy())
        lidar.append(obs["lidar"][0] * config.lidar_range)
        done = bool(info["done"][0])
        if t % every == 0 or t == steps or done:
            snaps.append(sim.layer(0, "searched"))
            snap_steps.append(t)
            overlays.append(_overlay(policy, sim))
        if done:
            terminated = bool(term[0])
            break
    return Recording(world, config, np.array(poses), np.array(lidar, np.float32), np.array(snaps),
                     np.array(snap_steps), np.array(rewards, np.float32), terminated, overlays)
