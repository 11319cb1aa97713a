"""``RolloutConfig``: what any run of a method over worlds needs (evaluations,
collections), and the protocol files of ``data/configs/`` that fill it."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import yaml

from toolkit.errors import AutosearchError
from toolkit.frontier.policy import FrontierConfig, check_alpha_range
from toolkit.methods import get_method
from toolkit.settings import config_relative, from_mapping, merge, to_plain
from toolkit.sim.config import SimConfig


#: Most episodes one run may plan (an evaluation's per world): its bookkeeping is per
#: episode, in memory.
MAX_EPISODES = 10_000_000
#: Most environments stepped together (4096 take about 0.6 GiB on 300 m worlds).
MAX_ENVS = 65_536


@dataclasses.dataclass(frozen=True)
class FallbackConfig:
    """When ``ppo-fallback`` hands the robot from the trained policy to camera frontier
    exploration and back (``toolkit.rl.fallback``)."""

    window_s: float = 15.0
    """The policy is stalled when it searched less than ``stall_m2`` in the last
    ``window_s`` seconds of its own driving. The defaults were the best of 26 rules
    tried on the procedural train split with two policies
    (docs/results/2026-12-23-frontier-fallback.md)."""
    stall_m2: float = 25.0
    """Searched area (m²) under which a window counts as stalled."""
    handback_m2: float = 100.0
    """The planner hands the robot back once it has searched this much (m²) since it
    took over (or when it has no goal left)."""

    def __post_init__(self) -> None:
        if not (self.window_s > 0 and self.stall_m2 >= 0 and self.handback_m2 > 0):
            raise AutosearchError(f"fallback: window_s and handback_m2 must be positive and stall_m2 non-negative, got "
                                  f"{self.window_s}, {self.handback_m2} and {self.stall_m2}")


@dataclasses.dataclass(frozen=True)
class RolloutConfig:
    """A method run over the worlds of a bank: episode j runs on world j mod W with
    the random streams j of ``seed``, whatever ``envs`` is."""

    method: str = "camera-frontier"
    """Method name (see ``autosearch eval --help`` or ``toolkit.methods``)."""
    alpha_range: tuple[float, float] = (0.5, 0.5)
    """Each episode draws its alpha uniformly from this range (LO == HI: fixed);
    methods without an alpha ignore it."""
    worlds: str = "data/worlds/subt.h5"
    """World bank file."""
    world_names: tuple[str, ...] = ()
    """Worlds of the bank to run on, in this order (empty: all, or those of ``split``)."""
    split: str = ""
    """With no ``world_names``: only the bank's worlds of this split (``train``, ``test``)."""
    episodes: int = 64
    """Episodes (per world in an evaluation, of the whole run in a collection)."""
    envs: int = 64
    """Environments stepped together (does not change the episodes)."""
    seed: int = 0
    """Seed of every episode's random streams."""
    sim: SimConfig = dataclasses.field(default_factory=SimConfig)
    """Robot, sensors and episode length; ``sim.random_start`` gives every episode its
    own start, drawn from its stream (the same for every method)."""
    frontier: FrontierConfig = dataclasses.field(default_factory=FrontierConfig)
    """Planner parameters (frontier methods)."""
    fallback: FallbackConfig = dataclasses.field(default_factory=FallbackConfig)
    """When ``ppo-fallback`` hands over between the policy and the planner."""
    checkpoint: str | None = None
    """Trained policy file, or a training run folder (its ``checkpoints/latest.pt``),
    for methods that need one."""
    shard: tuple[int, int] = (0, 1)
    """(I, M): run the I-th of M contiguous blocks of the run's episodes
    (``shard_range``); the shards of a run join into it exactly (``eval-join``,
    ``dataset merge``), since episode j keeps its streams j in any shard."""

    def __post_init__(self) -> None:
        method = get_method(self.method)
        check_alpha_range(*self.alpha_range)
        if self.episodes < 1 or self.envs < 1:
            raise AutosearchError(f"--episodes and --envs must be at least 1, got {self.episodes} and {self.envs}")
        if self.episodes > MAX_EPISODES:
            raise AutosearchError(f"episodes {self.episodes:,} (--episodes) is over the limit of {MAX_EPISODES:,} per "
                                  "run: split the work into several runs (other --seed values, or --shard for a "
                                  "collection)")
        if self.envs > MAX_ENVS:
            raise AutosearchError(f"envs {self.envs:,} (--envs) is over the limit of {MAX_ENVS:,} environments")
        if self.seed < 0:
            raise AutosearchError(f"--seed must be non-negative, got {self.seed}")
        if method.needs_checkpoint and self.checkpoint is None:
            raise AutosearchError(f"method {self.method!r} needs --checkpoint (a file written by 'autosearch train')")
        if self.checkpoint is not None and not method.needs_checkpoint:
            raise AutosearchError(f"method {self.method!r} runs no trained policy: leave out --checkpoint (the run "
                                  "would record a checkpoint it never read)")
        if self.split not in ("", "train", "test"):
            raise AutosearchError(f"split {self.split!r}: use train or test (or leave it out)")
        if self.split and self.world_names:
            raise AutosearchError("give world names or a split, not both")
        i, m = self.shard
        if not (m >= 1 and 0 <= i < m):
            raise AutosearchError(f"--shard {i}/{m}: give I/M with 0 <= I < M")
        if len(set(self.world_names)) != len(self.world_names):
            raise AutosearchError(f"world names repeat: {', '.join(self.world_names)}: give each world once")
        method.check(self)

    def to_dict(self) -> dict[str, Any]:
        """The resolved config as plain JSON types (``alpha_range`` null for a method
        that takes no alpha: it would not be true of the run)."""
        out = to_plain(self)
        if not self.uses_alpha:
            out["alpha_range"] = None
        return out

    def shard_range(self, total: int) -> range:
        """The episode indices of this shard, of a run of ``total`` episodes."""
        i, m = self.shard
        if m > total:
            raise AutosearchError(f"--shard {i}/{m}: more shards than the run's {total} episodes")
        return range(i * total // m, (i + 1) * total // m)

    @property
    def uses_alpha(self) -> bool:
        """Whether an alpha is drawn in this run (its method takes one)."""
        return get_method(self.method).uses_alpha

    @property
    def checkpoint_file(self) -> str | None:
        """``checkpoint`` as a file (a run folder's latest checkpoint)."""
        if self.checkpoint is None:
            return None
        path = Path(self.checkpoint)
        return str(path / "checkpoints" / "latest.pt") if path.is_dir() else str(path)

    def load_worlds(self):
        """The run's worlds: ``world_names`` in order, or the bank's (of ``split``)."""
        from toolkit.worldgen.bank import WorldBank

        bank = WorldBank.load(self.worlds, names=list(self.world_names) or None, split=self.split or None)
        if not len(bank):
            raise AutosearchError(f"{self.worlds!r} has no worlds of split {self.split!r}: see 'autosearch worlds "
                                  f"{self.worlds}'")
        return bank


def parse_shard(text: str) -> tuple[int, int]:
    """'I/M' -> (I, M)."""
    try:
        i, m = (int(v) for v in text.split("/"))
    except ValueError:
        raise AutosearchError(f"--shard {text!r} must look like I/M, e.g. 0/4 (the first of four shards)") from None
    if not (m >= 1 and 0 <= i < m):
        raise AutosearchError(f"--shard {text!r}: give I/M with 0 <= I < M")
    return i, m


class _DuplicateKey(yaml.YAMLError):
    def __init__(self, key: Any, line: int, first: int):
        self.key, self.line, self.first = key, line, first


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a mapping that names a key twice (PyYAML keeps
    the last silently, so a setting given twice would lose one without a word)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            lines: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":  # '<<: *anchor' may be overridden, by design
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    if key in lines:
                        raise _DuplicateKey(key, key_node.start_mark.line + 1, lines[key])
                except TypeError:  # an unhashable key: PyYAML refuses it itself
                    continue
                lines[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep)


def read_yaml(path: str | Path, what: str = "config") -> dict[str, Any]:
    """A YAML file that must hold a mapping (each key once), with one-line errors."""
    path = Path(path)
    if not path.is_file():
        kind = "a folder" if path.is_dir() else "not found"
        raise AutosearchError(f"{what} {str(path)!r} is {kind}: give a YAML file (see data/configs/ for the shipped ones)")
    try:
        data = yaml.load(path.read_text(), Loader=_UniqueKeyLoader)
    except UnicodeDecodeError:
        raise AutosearchError(f"{what} {str(path)!r} is not a text file: give a YAML file") from None
    except _DuplicateKey as exc:
        raise AutosearchError(f"{what} {str(path)!r} sets {exc.key!r} twice (lines {exc.first} and {exc.line}): keep "
                              "one") from None
    except yaml.YAMLError as exc:
        raise AutosearchError(f"{what} {str(path)!r} is not valid YAML ({type(exc).__name__}): fix it") from None
    if not isinstance(data, dict):
        raise AutosearchError(f"{what} {str(path)!r} must be a mapping of settings")
    return data


#: Settings of a protocol file that name files (read beside the file, see
#: ``toolkit.settings.config_relative``).
PATH_KEYS = ("worlds", "checkpoint")


def load_protocol(path: str | Path, method: str) -> dict[str, Any]:
    """The settings a protocol file gives ``method``: its top-level keys (worlds,
    world_names, episodes, envs, seed, sim, frontier, fallback) merged with ``methods[method]``
    (a method the file does not list takes the top-level settings alone); relative
    paths are read beside the file."""
    data = read_yaml(path)
    methods = data.pop("methods", {}) or {}
    if not isinstance(methods, dict):
        raise AutosearchError(f"config {str(path)!r}: 'methods' must map method names to their settings")
    extra = methods.get(method) or {}
    if not isinstance(extra, dict):
        raise AutosearchError(f"config {str(path)!r}: methods.{method} must be a mapping of settings")
    data.update(extra)
    data.pop("method", None)
    return config_relative(data, path, PATH_KEYS)


def resolve_settings(method: str, protocol: str | Path | None = None, overrides: dict[str, Any] | None = None,
                     sim_overrides: dict[str, Any] | None = None, sets: dict[str, Any] | None = None) -> dict[str, Any]:
    """Plain settings for ``method``: a protocol file's (if given), then ``sets``
    (``--set KEY=VALUE``, nested), then command-line ``overrides`` and ``sim_overrides``
    (simulator settings such as ``max_steps``); None values are left out."""
    settings = load_protocol(protocol, method) if protocol is not None else {}
    settings = merge(settings, sets or {}, nulls=True)
    settings.update({k: v for k, v in (overrides or {}).items() if v is not None})
    sim_extra = {k: v for k, v in (sim_overrides or {}).items() if v is not None}
    if sim_extra:
        sim = settings.get("sim") or {}
        if not isinstance(sim, dict):
            raise AutosearchError(f"config {str(protocol)!r}: 'sim' must be a mapping of simulator settings")
        settings["sim"] = {**sim, **sim_extra}
    return settings


def build_config(cls: type, method: str, settings: dict[str, Any], where: str = "settings") -> Any:
    """``cls`` (a RolloutConfig) from plain settings (a protocol file plus overrides);
    a method with simulator defaults (a trained policy's) starts from those."""
    defaults = get_method(method).default_sim(settings.get("checkpoint"))
    if defaults:
        sim = settings.get("sim") or {}
        if not isinstance(sim, dict):
            raise AutosearchError(f"{where}: 'sim' must be a mapping of simulator settings")
        settings = {**settings, "sim": {**defaults, **sim}}
    return from_mapping(cls, {**settings, "method": method}, where)
