"""Evaluate a method: every world's episodes through the rollout driver, with
per-episode figures and searched-area-vs-time and artifacts-found-vs-time curves."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from toolkit.evaluate.config import EvalConfig
from toolkit.memory import check_fits
from toolkit.policy import Policy
from toolkit.rollout.driver import EpisodeEnd, Observer, run_episodes
from toolkit.sim.batch import BatchSim
from toolkit.worldgen.bank import WorldBank

#: Columns of episodes.csv, in order. ``episode`` is the run's episode index j (world
#: j mod W, random streams j); ``steps`` its length; ``start_*`` its start pose;
#: ``artifacts_found`` of the world's ``artifacts_total`` by the episode's end;
#: ``end_reason`` one of ``END_REASONS``; ``agreement`` a learned frontier selector's
#: share of decisions that took its planner's own choice (NaN for other methods).
COLUMNS = ("method", "alpha", "world", "seed", "episode", "steps", "searched_m2", "time_s", "search_speed",
           "coverage", "path_m", "collisions", "decisions", "exhausted", "start_x", "start_y", "start_yaw",
           "artifacts_found", "artifacts_total", "end_reason", "agreement")
#: Why the robot stopped searching: the time limit; it ran out of goals (exhausted);
#: its map held no frontier (map frontier's paper rule); it collided.
END_REASONS = ("time", "exhausted", "map complete", "collision")


def end_reason(terminated: bool, exhausted: bool, map_complete: bool) -> str:
    """The ``END_REASONS`` entry of an episode."""
    if terminated:
        return "collision"
    if exhausted:
        return "map complete" if map_complete else "exhausted"
    return "time"


@dataclasses.dataclass
class EvalResult:
    """Per-episode rows (dicts keyed by ``COLUMNS``), sorted by world (bank order) and
    episode, and curves: float32 (E, T + 1) searched m² (``curves``) and artifacts found
    (``artifact_curves``) after reset and after each step, NaN after the episode's end;
    row i of each is episode i; ``kinds``: world name -> kind, for pooled summaries."""

    rows: list[dict]
    curves: np.ndarray
    env_steps: int
    seconds: float
    artifact_curves: np.ndarray | None = None
    kinds: dict[str, str] = dataclasses.field(default_factory=dict)


class CurveRecorder(Observer):
    """Searched m² and artifacts found of every slot after reset and after each step
    (a rollout observer)."""

    def __init__(self, max_steps: int):
        self.max_steps = max_steps
        self.done: dict[int, np.ndarray] = {}
        self.done_artifacts: dict[int, np.ndarray] = {}

    def bind(self, sim: BatchSim, policy) -> None:
        self.area = np.full((sim.num_envs, self.max_steps + 1), np.nan, np.float32)
        self.found = np.full((sim.num_envs, self.max_steps + 1), np.nan, np.float32)
        self._cell_m2 = sim.store.res**2

    def started(self, slots, episodes, obs, sim: BatchSim) -> None:
        self.area[slots] = np.nan
        self.found[slots] = np.nan
        self.area[slots, 0] = sim.searched_cells[slots] * self._cell_m2[sim.world[slots]]
        self.found[slots, 0] = sim.artifacts_found[slots]

    def stepped(self, t_before, actions, obs, sim: BatchSim) -> None:
        live = np.flatnonzero(sim.active)
        self.area[live, sim.t[live]] = sim.searched_cells[live] * self._cell_m2[sim.world[live]]
        self.found[live, sim.t[live]] = sim.artifacts_found[live]

    def finished(self, ends: list[EpisodeEnd], obs, sim: BatchSim) -> None:
        for e in ends:
            self.done[e.episode] = self.area[e.slot].copy()
            self.done_artifacts[e.episode] = self.found[e.slot].copy()


def check_eval_memory(config: EvalConfig, worlds: int) -> None:
    """Refuse an evaluation whose curves (float32, episodes x (max_steps + 1)) cannot
    fit in memory (those of its shard)."""
    n = len(config.shard_range(config.episodes * worlds))
    rows = n + min(config.envs, n)
    check_fits(rows * (config.sim.max_steps + 1) * 4 * 2, f"the curves of {n:,} episodes of {config.sim.max_steps:,} steps",
               "run fewer --episodes or shorter episodes (--max-steps), or split the run with --shard")


def run_eval(config: EvalConfig, bank: WorldBank, on_episode: Callable[[dict], None] | None = None,
             make_policy: Callable[[BatchSim], Policy] | None = None,
             observers: Sequence[Observer] = ()) -> EvalResult:
    """Run ``config.episodes`` episodes of ``config.method`` on every world of ``bank``
    (those of ``config.shard``; ``make_policy`` overrides the registry's policy, e.g. a
    network in training; ``observers`` see the rollout beside the curves' recorder)."""
    episodes = config.shard_range(config.episodes * len(bank))
    check_eval_memory(config, len(bank))
    curves = CurveRecorder(config.sim.max_steps)
    rows: dict[int, dict] = {}

    def row(e: EpisodeEnd) -> None:
        s = e.stats
        rows[e.episode] = r = {
            "method": config.method, "alpha": float(e.info["alpha"]), "world": bank[e.world].name,
            "seed": config.seed, "episode": e.episode, "steps": int(round(s["duration_s"] / config.sim.dt)),
            "searched_m2": s["searched_m2"], "time_s": s["duration_s"], "search_speed": s["search_speed"],
            "coverage": s["coverage"], "path_m": s["path_m"], "collisions": int(s["collisions"]),
            "decisions": int(e.info["decisions"]), "exhausted": bool(e.info["exhausted"]),
            "start_x": e.start[0], "start_y": e.start[1], "start_yaw": e.start[2],
            "artifacts_found": int(s["artifacts_found"]), "artifacts_total": len(bank[e.world].artifacts),
            "end_reason": end_reason(e.terminated, bool(e.info["exhausted"]), bool(e.info["map_complete"])),
            "agreement": float(e.info["agreement"]),
        }
        if on_episode is not None:
            on_episode(r)

    result = run_episodes(bank, config.sim, episodes, config.seed, config.envs, cfg=config,
                          make_policy=make_policy, observers=[curves, *observers], on_episode=row)
    order = sorted(rows, key=lambda j: (j % len(bank), j))
    return EvalResult([rows[j] for j in order], np.array([curves.done[j] for j in order]), result.env_steps,
                      result.seconds, np.array([curves.done_artifacts[j] for j in order]),
                      {w.name: w.kind for w in bank})
