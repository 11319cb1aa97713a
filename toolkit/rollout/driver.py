"""The one loop that runs episodes of a method: ``run_episodes``.

Episode j of a run runs on world ``j mod W`` with the random streams j of the run's
seed (the simulator's: a random start; the policy's: an alpha, random actions), set
through the simulator's reset hook when a slot takes the episode. All worlds share one
batch; slots take the next episode as they finish, and idle slots are switched off. So
an episode's trajectory does not depend on the batch size, the thread count, which slot
runs it, or which shard of the run it belongs to: ``eval``, ``collect``, ``view`` and
training-time evaluation give the same episodes for the same config.

The simulator steps with ``autoreset=False``: every episode keeps its final
observation, which observers see before the slot is reset.
"""

from __future__ import annotations

import dataclasses
import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.methods import build_policy
from toolkit.policy import EPISODE_INFO, OPTIONAL_EPISODE_INFO, Policy
from toolkit.sim.batch import EPISODE_FIELDS, BatchSim
from toolkit.sim.config import SimConfig
from toolkit.sim.rng import POLICY_STREAM, SIM_STREAM, episode_states
from toolkit.worldgen.bank import WorldBank


@dataclasses.dataclass
class EpisodeEnd:
    """A finished episode.

    Attributes:
        episode: its index j in the run.
        slot: the env that ran it.
        world: world index (j mod W).
        stats: ``EPISODE_FIELDS`` of the simulator (searched m², coverage, duration s,
            path m, collisions, search speed, world).
        info: the policy's ``EPISODE_INFO`` (alpha, decisions, exhausted) and
            ``OPTIONAL_EPISODE_INFO`` (map_complete).
        start: (x, y, yaw) where it started.
        terminated: it ended in a collision (else the time limit).
    """

    episode: int
    slot: int
    world: int
    stats: dict[str, float]
    info: dict[str, Any]
    start: tuple[float, float, float]
    terminated: bool


class Observer:
    """Sees a rollout as it runs (recorders of curves, datasets, frames); subclasses
    override what they need."""

    def bind(self, sim: BatchSim, policy: Policy) -> None:
        """Called once, before the first reset, with the rollout's sim and policy."""
        return None

    def started(self, slots: np.ndarray, episodes: np.ndarray, obs: dict[str, np.ndarray], sim: BatchSim) -> None:
        """``slots`` began ``episodes``; ``obs`` holds their first observations."""
        return None

    def stepped(self, t_before: np.ndarray, actions: np.ndarray, obs: dict[str, np.ndarray], sim: BatchSim) -> None:
        """Every active slot took a step (``sim.reward`` etc. hold its results)."""
        return None

    def finished(self, ends: list[EpisodeEnd], obs: dict[str, np.ndarray], sim: BatchSim) -> None:
        """Episodes ended; ``obs`` holds their final observations (slots reset next)."""
        return None


@dataclasses.dataclass
class RolloutResult:
    episodes: int
    """Episodes finished."""
    env_steps: int
    """Steps taken by active slots."""
    seconds: float
    sim: BatchSim
    """The simulator, as the rollout left it."""


def place_episode(sim: BatchSim, slot: int, episode: int, seed: int) -> None:
    """Make ``slot``'s next reset begin episode ``episode`` of a run of ``seed``: on
    world ``episode`` mod W, with that episode's own simulator stream."""
    sim.next_world[slot] = episode % len(sim.store)
    sim.rng[slot] = episode_states(seed, [episode], SIM_STREAM)[0]


class _Slots:
    """Which episode each env slot runs: slots take the run's next episode as they
    finish (the simulator's reset hook sets its world and random stream), and go idle
    when none is left; the policy and observers hear of each start."""

    def __init__(self, episodes: Sequence[int], seed: int):
        self.todo = deque(int(j) for j in episodes)
        self.seed = seed
        self.episode = np.full(0, -1, np.int64)
        self.starting: list[tuple[int, int]] = []

    def assign(self, env_ids: np.ndarray, sim: BatchSim) -> None:
        """The reset hook: give each finished slot the next episode, or idle it."""
        for i in env_ids:
            if not self.todo:
                self.episode[i] = -1
                sim.active[i] = False  # idle from now on
                continue
            j = self.todo.popleft()
            self.episode[i] = j
            place_episode(sim, int(i), j, self.seed)
            self.starting.append((int(i), j))

    def begin(self, policy: Policy, observers: Sequence[Observer], obs: dict[str, np.ndarray], sim: BatchSim) -> None:
        """Tell the policy (with each episode's own stream) and observers of the
        episodes that began since the last call."""
        if not self.starting:
            return
        slots = np.array([s for s, _ in self.starting], np.int64)
        eps = np.array([j for _, j in self.starting], np.int64)
        self.starting.clear()
        policy.begin_episodes(slots, episode_states(self.seed, eps, POLICY_STREAM))
        for o in observers:
            o.started(slots, eps, obs, sim)


def _ends(ids: np.ndarray, slots: _Slots, policy: Policy, sim: BatchSim, starts: np.ndarray) -> list[EpisodeEnd]:
    """The episodes that just ended in slots ``ids``."""
    extra = policy.episode_info(ids)
    return [
        EpisodeEnd(
            episode=int(slots.episode[i]), slot=int(i), world=int(sim.world[i]),
            stats=dict(zip(EPISODE_FIELDS, sim.episode[i].tolist())),
            info={**{f: np.asarray(extra[f])[k].item() for f in EPISODE_INFO},
                  **{f: np.asarray(extra[f])[k].item() if f in extra else v for f, v in OPTIONAL_EPISODE_INFO.items()}},
            start=tuple(starts[i].tolist()), terminated=bool(sim.terminated[i]),
        )
        for k, i in enumerate(ids)
    ]


def run_episodes(
    bank: WorldBank,
    sim_config: SimConfig,
    episodes: Sequence[int],
    seed: int,
    envs: int,
    cfg: Any = None,
    make_policy: Callable[[BatchSim], Policy] | None = None,
    observers: Sequence[Observer] = (),
    on_episode: Callable[[EpisodeEnd], None] | None = None,
    step_limit: int | None = None,
) -> RolloutResult:
    """Run ``episodes`` (indices j of the run) on ``bank``.

    Args:
        bank: the run's worlds (episode j on world j mod W).
        sim_config: simulator settings.
        episodes: which episode indices to run (e.g. a shard's block), in order.
        seed: the run's seed.
        envs: slots stepped together (at most one per episode).
        cfg: the ``RolloutConfig`` the registry builds the policy from ...
        make_policy: ... or a function of the sim that returns it.
        observers: see ``Observer``.
        on_episode: called for every finished episode, after the observers.
        step_limit: stop after this many steps (unfinished episodes are not reported:
            for ``view --steps``).
    """
    slots = _Slots(episodes, seed)
    if not slots.todo:
        raise AutosearchError("no episodes to run")
    n = min(int(envs), len(slots.todo))
    slots.episode = np.full(n, -1, np.int64)
    sim = BatchSim(bank, sim_config, num_envs=n, seed=seed, reset_hook=slots.assign, autoreset=False)
    if make_policy is not None:
        policy = make_policy(sim)
    elif cfg is not None:
        policy = build_policy(sim, cfg)
    else:
        raise TypeError("run_episodes needs cfg or make_policy")
    for o in observers:
        o.bind(sim, policy)
    t0 = time.perf_counter()
    obs = sim.reset()
    starts = sim.pose.copy()
    slots.begin(policy, observers, obs, sim)
    steps = env_steps = finished = 0
    while sim.active.any() and (step_limit is None or steps < step_limit):
        actions = policy.act(obs, sim)
        t_before = sim.t.copy()
        obs, _, _, _, step_info = sim.step(actions)
        steps += 1
        env_steps += int(np.count_nonzero(sim.active))
        for o in observers:
            o.stepped(t_before, actions, obs, sim)
        done = step_info["done"]
        if not done.any():
            continue
        ids = np.flatnonzero(done)
        ends = _ends(ids, slots, policy, sim, starts)
        for o in observers:
            o.finished(ends, obs, sim)
        if on_episode is not None:
            for e in ends:
                on_episode(e)
        finished += len(ends)
        obs = sim.reset_envs(done)
        starts[ids] = sim.pose[ids]
        slots.begin(policy, observers, obs, sim)
    return RolloutResult(finished, env_steps, time.perf_counter() - t0, sim)
