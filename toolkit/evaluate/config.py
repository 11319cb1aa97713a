"""``EvalConfig``: one evaluation (a method, its alphas, worlds, episodes), loadable from
a YAML file in ``data/configs/`` and overridable from the CLI."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import yaml

from toolkit.errors import AutosearchError
from toolkit.frontier.policy import FrontierConfig, check_alpha_range
from toolkit.sim.config import SimConfig
from toolkit.sim.policies import method_names


@dataclasses.dataclass(frozen=True)
class RolloutConfig:
    """What any run of a policy over worlds needs (evaluations and collections)."""

    method: str = "camera-frontier"
    """Policy: a frontier method (see ``toolkit.frontier.policy.METHODS``) or ``random``."""
    alpha_range: tuple[float, float] = (0.5, 0.5)
    """Each episode draws its alpha uniformly from this range (LO == HI: fixed)."""
    worlds: str = "data/worlds/subt.h5"
    """World bank file."""
    world_names: tuple[str, ...] = ()
    """Worlds of the bank to run on (empty: all)."""
    episodes: int = 64
    """Episodes (per world in an evaluation, of the whole run in a collection)."""
    envs: int = 64
    """Environments stepped together."""
    seed: int = 0
    """Seed of the sim's and the policy's random streams."""
    sim: SimConfig = dataclasses.field(default_factory=SimConfig)
    """Robot, sensors and episode length."""
    frontier: FrontierConfig = dataclasses.field(default_factory=FrontierConfig)
    """Planner parameters (frontier methods)."""

    def __post_init__(self) -> None:
        if self.method not in method_names():
            raise AutosearchError(f"unknown method {self.method!r}: use one of {', '.join(method_names())}")
        check_alpha_range(*self.alpha_range)
        if self.episodes < 1 or self.envs < 1:
            raise AutosearchError(f"--episodes and --envs must be at least 1, got {self.episodes} and {self.envs}")
        if self.seed < 0:
            raise AutosearchError(f"--seed must be non-negative, got {self.seed}")

    def to_dict(self) -> dict[str, Any]:
        """The resolved config as plain JSON types."""
        d = dataclasses.asdict(self)
        d["sim"] = self.sim.to_dict()
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


@dataclasses.dataclass(frozen=True)
class EvalConfig(RolloutConfig):
    """What an evaluation runs: ``episodes`` per world."""


#: Settings given as lists in files and on the command line, held as tuples.
_TUPLE_SETTINGS = ("alpha_range", "world_names", "shard", "author")


def typed_settings(settings: dict[str, Any]) -> dict[str, Any]:
    """Plain settings (a protocol file plus CLI overrides) with ``sim`` and ``frontier``
    dicts made configs and list-valued settings made tuples."""
    s = dict(settings)
    if isinstance(s.get("sim"), dict):
        s["sim"] = SimConfig.from_dict(s["sim"])
    if isinstance(s.get("frontier"), dict):
        try:
            s["frontier"] = FrontierConfig(**s["frontier"])
        except TypeError as exc:
            raise AutosearchError(f"frontier settings: {exc}") from None
    for key in _TUPLE_SETTINGS:
        if key in s:
            s[key] = tuple(s[key])
    return s


def load_protocol(path: str | Path, method: str) -> dict[str, Any]:
    """The settings a protocol file gives ``method``: its top-level keys (worlds,
    world_names, episodes, envs, seed, sim, frontier) merged with ``methods[method]``."""
    path = Path(path)
    if not path.is_file():
        raise AutosearchError(f"config {str(path)!r} not found: see data/configs/ for the shipped ones")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise AutosearchError(f"config {str(path)!r} is not valid YAML ({type(exc).__name__}): fix it") from None
    if not isinstance(data, dict):
        raise AutosearchError(f"config {str(path)!r} must be a mapping of settings")
    methods = data.pop("methods", {}) or {}
    if method not in methods:
        raise AutosearchError(f"config {str(path)!r} has no settings for method {method!r}; it has: {', '.join(methods)}")
    data.update(methods[method] or {})
    known = {f.name for f in dataclasses.fields(EvalConfig)} - {"method"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise AutosearchError(f"config {str(path)!r}: unknown setting(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
    return data


def build_config(method: str, settings: dict[str, Any]) -> EvalConfig:
    """An EvalConfig from plain settings (a protocol file plus CLI overrides)."""
    return EvalConfig(method=method, **typed_settings(settings))
