"""The Gymnasium id of the search env, its keyword settings, and its ``EnvSpec``.

``autosearch/Search-v0`` is registered when ``toolkit.gym_env`` is imported (Gymnasium
1.x loads no plugins by itself): ``gym.make`` gives the single env ``SearchEnv`` (one
robot, for libraries that vectorise themselves), ``gym.make_vec`` the batched
``SearchVectorEnv``. Both take the keyword settings of ``EnvConfig``, checked like
every config of the toolkit (one-line ``AutosearchError``)::

    import gymnasium as gym
    import toolkit.gym_env  # registers autosearch/Search-v0

    env = gym.make_vec("autosearch/Search-v0", num_envs=8, worlds="data/worlds/procedural.h5",
                       world_names=["tunnel100_train_000"], sim={"max_steps": 200})

Rollout datasets record the same id and settings as Minari's ``env_spec``
(``env_spec_json``), so ``minari.load_dataset(...).recover_environment()`` builds the
env they were collected in. This module names the envs by their import paths and
never imports them, so the dataset writer can use it without importing the envs.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from toolkit.errors import AutosearchError
from toolkit.settings import from_mapping, to_plain
from toolkit.sim.config import SimConfig

ENV_ID = "autosearch/Search-v0"
ENTRY_POINT = "toolkit.gym_env:SearchEnv"
VECTOR_ENTRY_POINT = "toolkit.gym_env:SearchVectorEnv"
#: Where the shipped world banks are found when a relative path is not in the current folder.
TOOLKIT_ROOT = Path(__file__).resolve().parents[1]


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Keyword settings of ``autosearch/Search-v0`` (``gym.make``, ``gym.make_vec``)."""

    worlds: str = "data/worlds/procedural.h5"
    """World bank file; a relative path is read from the current folder, else from the
    toolkit's own folder (where the shipped banks are)."""
    world_names: tuple[str, ...] = ()
    """Worlds of the bank, in this order (empty: all, or those of ``split``)."""
    split: str = "train"
    """With no ``world_names``: the bank's worlds of this split (``train``, ``test``; empty: all)."""
    sim: SimConfig = dataclasses.field(default_factory=SimConfig)
    """Robot, sensors, crops, episode length (a mapping of ``SimConfig`` settings, or one)."""
    seed: int = 0
    """Seed of the episodes' random streams until ``reset(seed=...)`` gives another."""

    def __post_init__(self) -> None:
        if self.split not in ("", "train", "test"):
            raise AutosearchError(f"{ENV_ID} split {self.split!r}: use train, test or '' (all worlds)")
        if self.seed < 0:
            raise AutosearchError(f"{ENV_ID} seed must be non-negative, got {self.seed}")
        if len(set(self.world_names)) != len(self.world_names):
            raise AutosearchError(f"{ENV_ID} world_names repeat: {', '.join(self.world_names)}; give each world once")

    def bank_file(self) -> Path:
        """``worlds`` as a file that exists, or one line saying where it was looked for."""
        path = Path(self.worlds)
        for candidate in (path,) if path.is_absolute() else (path, TOOLKIT_ROOT / path):
            if candidate.is_file():
                return candidate
        raise AutosearchError(f"{ENV_ID}: world bank {self.worlds!r} not found (from the current folder or the "
                              "toolkit's folder): pass worlds=PATH to gym.make, or to recover_environment(...)")

    def load_worlds(self):
        """The env's worlds: ``world_names`` in order, or the bank's (of ``split``)."""
        from toolkit.worldgen.bank import WorldBank

        bank = WorldBank.load(self.bank_file(), names=list(self.world_names) or None,
                              split=None if self.world_names or not self.split else self.split)
        if not len(bank):
            raise AutosearchError(f"{ENV_ID}: {self.worlds!r} has no worlds of split {self.split!r}: give world_names "
                                  "or another split")
        return bank


def env_config(worlds: Any = None, **settings: Any) -> tuple[EnvConfig, Any]:
    """The checked settings and, where ``worlds`` is a WorldBank or a list of World
    (not a file), those worlds (else None: load them with ``EnvConfig.load_worlds``)."""
    given = None
    if worlds is not None and not isinstance(worlds, (str, os.PathLike)):
        given, worlds = worlds, None
    data = {k: v for k, v in {"worlds": worlds, **settings}.items() if v is not None}
    if isinstance(data.get("worlds"), os.PathLike):
        data["worlds"] = os.fspath(data["worlds"])
    if isinstance(data.get("sim"), Mapping) and not isinstance(data["sim"], dict):
        data["sim"] = dict(data["sim"])
    return from_mapping(EnvConfig, data, f"{ENV_ID} settings"), given


def env_spec_json(worlds: str, world_names, sim: SimConfig) -> str:
    """Minari's ``env_spec`` of data collected on ``world_names`` of bank file ``worlds``
    under ``sim``: the id, its entry points and these keyword settings, as JSON."""
    from gymnasium.envs.registration import EnvSpec

    kwargs = {"worlds": str(worlds), "world_names": list(world_names), "split": "", "sim": to_plain(sim)}
    return EnvSpec(id=ENV_ID, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT,
                   kwargs=kwargs).to_json()


def register_envs() -> None:
    """Register ``autosearch/Search-v0`` with Gymnasium (once)."""
    import gymnasium as gym

    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT)
