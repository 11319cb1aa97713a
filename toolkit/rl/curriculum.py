"""A curriculum across worlds: each env has a level, and its next episode runs on a
world of that level, drawn uniformly.

Modes:

- ``levels`` (default): the procedural train split grouped by size (100 -> 200 ->
  300 m) and difficulty (easy: <= ``easy_max``, then hard), both kinds (tunnel, urban)
  in every level, with SubT layouts as the top level (minus ``held_out``, the worlds
  evaluated on). An env moves up a level when a full episode reaches
  ``promote_coverage`` of its world's reachable area or searches at ``promote_rate`` m²/s
  over the budget without a collision, and down a level on a collision (with
  ``demote_on_collision``). Envs start at ``start_level``. A share ``review`` of the
  episodes runs on a level drawn at or below the env's own.
- ``none``: one level, every chosen world.
- ``paper``: the paper's set-up: ``paper_worlds`` (three urban worlds) mixed, one level.

The procedural test split is never trained on.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.world import World

MODES = ("levels", "none", "paper")


@dataclasses.dataclass(frozen=True)
class CurriculumConfig:
    """How envs are given worlds during training."""

    mode: str = "levels"
    """``levels``, ``none`` or ``paper`` (see the module doc)."""
    promote_coverage: float = 0.5
    """Coverage of a full episode that moves its env up a level."""
    promote_rate: float = 1.0
    """... or search rate over the budget (m²/s) that does, without a collision."""
    demote_on_collision: bool = True
    """A collision moves the env down a level."""
    start_level: int = 0
    """Level of every env at the start."""
    review: float = 0.25
    """Probability that an env's next episode runs on a level drawn uniformly from those
    at or below its own, so skills of easier levels are not forgotten (without it, every
    env soon sat on the top level and the policy specialised there:
    docs/results/2026-12-15-training-design-choices.md)."""
    easy_max: float = 0.4
    """Procedural worlds of difficulty up to this are a size's easy level."""
    subt_top: bool = True
    """SubT layouts form the top level (mode ``levels``)."""
    held_out: tuple[str, ...] = ("urban_circuit_practice_03", "urban_circuit_01", "urban_circuit_05")
    """SubT worlds never trained on (the evaluation worlds)."""
    paper_worlds: tuple[str, ...] = ("urban_circuit_practice_03", "urban_circuit_01", "urban_circuit_05")
    """Mode ``paper``: Urban Circuit Practice 03 and two stand-ins for the unpublished
    Urban Alpha and Beta courses (urban circuit worlds of similar size)."""

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise AutosearchError(f"curriculum.mode {self.mode!r}: use one of {', '.join(MODES)}")
        if not 0 <= self.promote_coverage <= 1 or self.promote_rate < 0:
            raise AutosearchError("curriculum.promote_coverage must be in [0, 1] and promote_rate non-negative")
        if self.start_level < 0:
            raise AutosearchError("curriculum.start_level must be non-negative")
        if not 0 <= self.review <= 1:
            raise AutosearchError("curriculum.review must be a probability in [0, 1]")


@dataclasses.dataclass
class Level:
    name: str
    worlds: list[int]
    """Indices into the training bank."""


def build_levels(bank: Sequence[World], config: CurriculumConfig) -> list[Level]:
    """The levels of ``config.mode`` over ``bank`` (procedural and SubT worlds mixed)."""
    index = {w.name: i for i, w in enumerate(bank)}
    if config.mode == "paper":
        missing = [n for n in config.paper_worlds if n not in index]
        if missing:
            raise AutosearchError(f"curriculum.paper_worlds {missing} are not in the training worlds")
        return [Level("paper: " + ", ".join(config.paper_worlds), [index[n] for n in config.paper_worlds])]
    train = [i for i, w in enumerate(bank) if w.split == "train"]
    subt = [i for i, w in enumerate(bank) if w.kind.startswith("subt") and w.name not in config.held_out]
    if any(w.split == "test" for w in bank):
        raise AutosearchError("the training worlds include the procedural test split: it is held out, remove it")
    if config.mode == "none":
        worlds = [i for i, w in enumerate(bank) if w.name not in config.held_out]
        if not worlds:
            raise AutosearchError("no training worlds left after removing the held-out ones")
        return [Level("all", worlds)]
    levels = []
    sizes = sorted({round(bank[i].size_m[0]) for i in train})
    for size in sizes:
        for band, keep in (("easy", lambda d: d <= config.easy_max), ("hard", lambda d: d > config.easy_max)):
            ids = [i for i in train if round(bank[i].size_m[0]) == size and keep(bank[i].difficulty)]
            if ids:
                levels.append(Level(f"{size} m {band}", ids))
    if config.subt_top and subt:
        levels.append(Level("SubT layouts", subt))
    if not levels:
        raise AutosearchError("no training levels: give a bank with a procedural train split or SubT worlds")
    return levels


class Curriculum:
    """Per-env levels and the reset hook that gives each env a world of its level.

    ``update(records)`` applies finished episodes (dicts with ``env``, ``coverage``,
    ``search_rate``, ``collision``, ``full``); ``state()``/``load_state()`` save and
    restore levels and the random stream (for ``--resume``).
    """

    def __init__(self, bank: Sequence[World], config: CurriculumConfig, num_envs: int, seed: int):
        self.config = config
        self.levels = build_levels(bank, config)
        self.level = np.full(num_envs, min(config.start_level, len(self.levels) - 1), np.int64)
        self.rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(7,)))

    def __call__(self, env_ids: np.ndarray, sim) -> None:
        for i in env_ids:
            level = int(self.level[i])
            if level > 0 and self.rng.random() < self.config.review:
                level = int(self.rng.integers(level + 1))
            worlds = self.levels[level].worlds
            sim.next_world[i] = worlds[int(self.rng.integers(len(worlds)))]

    def update(self, records: list[dict]) -> None:
        c = self.config
        top = len(self.levels) - 1
        for r in records:
            i = r["env"]
            if r["collision"]:
                if c.demote_on_collision:
                    self.level[i] = max(self.level[i] - 1, 0)
            elif r["full"] and (r["coverage"] >= c.promote_coverage or r["search_rate"] >= c.promote_rate):
                self.level[i] = min(self.level[i] + 1, top)

    def histogram(self) -> np.ndarray:
        """Envs per level."""
        return np.bincount(self.level, minlength=len(self.levels))

    def state(self) -> dict:
        return {"level": self.level.tolist(), "rng": self.rng.bit_generator.state}

    def load_state(self, state: dict) -> None:
        level = np.asarray(state["level"], np.int64)
        if level.shape != self.level.shape or level.max(initial=0) >= len(self.levels):
            raise AutosearchError(f"the checkpoint's curriculum has {level.size} envs / levels up to {level.max()}, "
                                  f"this run {self.level.size} envs and {len(self.levels)} levels: resume with the "
                                  "run's own settings")
        self.level = level
        self.rng.bit_generator.state = state["rng"]


def training_bank(procedural: str | None, subt: str | None, config: CurriculumConfig) -> WorldBank:
    """The worlds a curriculum draws from: the procedural bank's train split and the
    SubT bank's layouts (for ``paper`` mode: only ``paper_worlds``)."""
    worlds: list[World] = []
    if config.mode == "paper":
        if subt is None:
            raise AutosearchError("curriculum mode 'paper' needs the SubT bank (subt_worlds)")
        return WorldBank.load(subt, names=list(config.paper_worlds))
    if procedural:
        worlds += list(WorldBank.load(procedural, split="train"))
    if subt and (config.mode == "none" or config.subt_top):
        worlds += [w for w in WorldBank.load(subt) if w.name not in config.held_out]
    return WorldBank(worlds)
