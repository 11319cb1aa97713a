"""Collect rollouts: drive a ``BatchSim`` with a policy and write every finished
episode to a dataset folder (``DatasetWriter``).

Episodes are numbered 0 .. K-1 over the whole run; episode j runs on world j mod W and
draws its random streams (the sim's start, the frontier planner's alpha) from stream j
of the run's seed, whichever env slot and shard it runs in. So a run's episodes do not
depend on ``envs`` or on sharding: ``--shard I/M`` collects the contiguous block
[I K / M, (I + 1) K / M) and the merged shards equal one run, episode for episode (for
the frontier methods; ``random`` draws from one stream per batch). Each env steps with
``autoreset=False`` and is reset by hand, so every episode keeps its final observation
(N + 1 observations for N steps). With a guide (``CollectConfig.guide``), a frontier
guide observes every state the method acts on and its values are stored as
``infos/guide``, so behaviour cloning can teach a guided policy to follow it. Finished
episodes are flushed to disk at once, or, when flushes get expensive (tens of thousands
of episodes), within ``FLUSH_SPACING`` times the last flush's duration.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.dataset import schema
from toolkit.dataset.episode import Episode
from toolkit.dataset.files import load_metadata, locate
from toolkit.dataset.writer import DatasetWriter, check_folder, is_dataset
from toolkit.errors import AutosearchError
from toolkit.frontier.guide import FrontierGuide, GuideConfig, GuidedPolicy, saved_guide
from toolkit.memory import check_fits
from toolkit.methods import build_policy, get_method, method_names
from toolkit.policy import Labelled
from toolkit.provenance import file_sha256, git_commit, package_versions
from toolkit.rollout.config import FallbackConfig, RolloutConfig, build_config, resolve_settings
from toolkit.settings import convert, from_mapping, to_plain
from toolkit.rollout.driver import EpisodeEnd, Observer, run_episodes
from toolkit.sim import observation
from toolkit.sim.batch import BatchSim
from toolkit.sim.config import with_added
from toolkit.worldgen.bank import WorldBank

#: A flush waits until this many times the previous flush's duration has passed since
#: it: frontier episodes that end together are written at once, and runs of many short
#: episodes (whose main_data.hdf5 rewrite grows with the episode count) spend at most
#: about 1/(1 + FLUSH_SPACING) of their time writing. Finished episodes wait in memory
#: for that long at most; Ctrl-C writes them before stopping.
FLUSH_SPACING = 10.0


@dataclasses.dataclass(frozen=True)
class CollectConfig(RolloutConfig):
    """What a collection runs: ``episodes`` of the whole run (all shards together), on
    world j mod W for episode j; ``envs`` does not change the episodes."""

    envs: int = 16
    """Environments stepped together (does not change the episodes)."""
    shard: tuple[int, int] = (0, 1)
    """(I, M): collect the I-th of M contiguous blocks of the run's episodes."""
    dataset_id: str | None = None
    """'namespace/name-vN' (default: autosearch/<folder name>, with -v0 added if needed)."""
    description: str = ""
    """Human description (default: one written from the settings)."""
    author: tuple[str, ...] = ()
    """Authors (Minari's ``author``, shown by ``minari list``)."""
    expert: str | None = None
    """A method asked at every step while ``method`` drives, its actions stored as
    ``infos/expert_action`` (DAgger labels: e.g. ``camera-frontier`` labelling the
    states a trained policy visits); built with the run's alpha range and planner
    settings. None: no labels."""
    guide: GuideConfig = dataclasses.field(default_factory=GuideConfig)
    """A frontier guide run beside the method (``toolkit.frontier.guide``, the one of
    ``TrainConfig.guide``), its values at every observation stored as ``infos/guide``
    for the warm start of a guided policy (the settings must equal the training's).
    Off by default."""

    def __post_init__(self) -> None:
        super().__post_init__()
        i, m = self.shard
        if not (m >= 1 and 0 <= i < m):
            raise AutosearchError(f"--shard {i}/{m}: give I/M with 0 <= I < M")
        if m > self.episodes:
            raise AutosearchError(f"--shard {i}/{m}: more shards than the run's {self.episodes} episodes")
        if self.dataset_id is not None:
            schema.parse_dataset_id(self.dataset_id)
        if self.guide.enabled and self.sim.discrete_actions:
            raise AutosearchError("--guide needs continuous actions (a guided policy drives (v, w)): leave it out")
        if self.expert is not None:
            expert = get_method(self.expert)
            if expert.needs_checkpoint:
                raise AutosearchError(f"--expert {self.expert!r} needs a checkpoint of its own: use a planner "
                                      f"({', '.join(m for m in method_names() if not get_method(m).needs_checkpoint)})")

    def expert_config(self) -> CollectConfig:
        """The expert's run settings: this run's, with its method (so a ``guide-follower``
        expert follows the run's guide)."""
        return dataclasses.replace(self, method=self.expert, checkpoint=None, expert=None)

    @property
    def episode_range(self) -> range:
        """The run's episode indices this shard collects."""
        i, m = self.shard
        return range(i * self.episodes // m, (i + 1) * self.episodes // m)


def build_collect_config(method: str, protocol: str | os.PathLike | None = None,
                         overrides: dict[str, Any] | None = None,
                         sim_overrides: dict[str, Any] | None = None) -> CollectConfig:
    """A CollectConfig from an evaluation protocol file (``data/configs/*.yaml``: its
    worlds, seed, envs, sim and frontier settings and the method's alpha range; its
    per-world ``episodes`` times the number of worlds) and command-line overrides
    (None values ignored)."""
    overrides = dict(overrides or {})
    guide = overrides.pop("guide", None)
    settings = resolve_settings(method, protocol, overrides, sim_overrides)
    if guide is not None:  # --guide METHOD keeps the protocol's other guide settings
        base = settings.get("guide") or {}
        if not isinstance(base, dict):
            raise AutosearchError(f"config {str(protocol)!r}: 'guide' must be a mapping of guide settings")
        settings["guide"] = {**base, "method": guide}
    if protocol is not None and "episodes" in settings and (overrides or {}).get("episodes") is None:
        # the protocol's episodes are per world; a collection counts the whole run
        where = str(protocol)
        protocol_episodes = convert(settings["episodes"], int, f"{where}.episodes")
        names = convert(settings.get("world_names") or (), tuple[str, ...], f"{where}.world_names")
        split = convert(settings.get("split") or "", str, f"{where}.split")
        index = WorldBank.index(convert(settings.get("worlds", CollectConfig.worlds), str, f"{where}.worlds"))
        count = len(names) if names else sum(1 for e in index if not split or e.get("split", "") == split)
        settings["episodes"] = protocol_episodes * count
    return build_config(CollectConfig, method, settings, where=str(protocol) if protocol else "settings")


def check_collect_memory(cfg: CollectConfig) -> None:
    """Refuse a collection whose per-env episode buffers cannot fit in memory."""
    sim = cfg.sim
    crops = 2 * len(sim.crop_scales) * sim.crop_size**2  # map and searched codes, uint8
    row = (4 * sim.lidar_beams + crops + 12 + 28 + 8 + 4 + 2 + (8 if cfg.expert else 0)
           + 4 * cfg.guide.dim)  # observations, infos, action, reward, flags, the expert's label, the guide
    envs = min(cfg.envs, len(cfg.episode_range))
    check_fits(envs * (sim.max_steps + 1) * row * 2, f"recording {envs} episodes of {sim.max_steps:,} steps at once",
               "use fewer --envs or shorter episodes (--max-steps)")


def parse_shard(text: str) -> tuple[int, int]:
    """'I/M' -> (I, M)."""
    try:
        i, m = (int(v) for v in text.split("/"))
    except ValueError:
        raise AutosearchError(f"--shard {text!r} must look like I/M, e.g. 0/4 (the first of four shards)") from None
    if not (m >= 1 and 0 <= i < m):
        raise AutosearchError(f"--shard {text!r}: give I/M with 0 <= I < M")
    return i, m


@dataclasses.dataclass
class CollectResult:
    path: Path
    episodes: int
    steps: int
    seconds: float
    write_seconds: float
    """Time spent writing and committing flushes."""
    finish_seconds: float
    """Time of the final consolidation into one file."""
    bytes: int
    """Size of data/ on disk at the end."""
    total_steps: int = 0
    """Transitions in the dataset (``steps`` counts those collected by this call)."""
    resumed_from: int | None = None
    """Episodes already committed when this call resumed the collection (None: a new one)."""


def _description(cfg: CollectConfig, bank: WorldBank) -> str:
    lo, hi = cfg.alpha_range
    alpha = "" if cfg.method == "random" else (f", alpha {lo:g}" if lo == hi else f", alpha ~ U({lo:g}, {hi:g})")
    names = ", ".join(bank.names[:4]) + (f" and {len(bank) - 4} more" if len(bank) > 4 else "")
    shard = "" if cfg.shard[1] == 1 else f", shard {cfg.shard[0]}/{cfg.shard[1]}"
    expert = "" if cfg.expert is None else f" labelled by {cfg.expert}"
    expert += f", guided by {cfg.guide.method}" if cfg.guide.enabled else ""
    return (f"{cfg.method} rollouts{expert}{alpha} on {len(bank)} world(s) of {Path(cfg.worlds).name} ({names}): "
            f"{cfg.episodes} episodes of up to {cfg.sim.max_steps} steps of {cfg.sim.dt:g} s, seed {cfg.seed}{shard}")


def build_metadata(cfg: CollectConfig, bank: WorldBank, dataset_id: str, argv: list[str] | None) -> dict[str, Any]:
    """Every metadata key except the totals and size (the writer adds those)."""
    r = cfg.episode_range
    commit, versions = git_commit(), package_versions()
    return {
        "dataset_id": dataset_id,
        "data_format": schema.DATA_FORMAT,
        "minari_version": schema.MINARI_VERSION,
        "observation_space": schema.space_json(schema.observation_space(cfg.sim)),
        "action_space": schema.space_json(schema.action_space(cfg.sim)),
        "jpeg_encoding": False,
        "format": schema.FORMAT,
        "format_version": schema.FORMAT_VERSION,
        "description": cfg.description or _description(cfg, bank),
        "algorithm_name": cfg.method,
        "author": list(cfg.author),
        "author_email": [],
        "code_permalink": f"autosearch {versions.get('autosearch', '?')}, git {commit or 'unknown'}",
        "sim_config": cfg.sim.to_dict(),
        "policy": {
            "method": cfg.method,
            "alpha_range": list(cfg.alpha_range),
            "frontier": to_plain(cfg.frontier) if any(get_method(m).uses_alpha for m in (cfg.method, cfg.expert) if m)
            else None,
            **({"fallback": to_plain(cfg.fallback)} if cfg.method == "ppo-fallback" else {}),
            "expert": cfg.expert,
        },
        "seed": cfg.seed,
        "worlds": [{"name": w.name, "bank": 0, "reachable_area_m2": float(w.reachable_area_m2)} for w in bank],
        "world_banks": [{"file": str(cfg.worlds), "sha256": file_sha256(cfg.worlds)}],
        "collection": {
            "episodes_planned": cfg.episodes,
            "shard": list(cfg.shard),
            "episode_indices": [r.start, r.stop],
            "envs": cfg.envs,
            "complete": False,
            "command": list(argv if argv is not None else sys.argv),
            "config": cfg.to_dict(),
        },
        "info_fields": schema.info_fields(cfg.expert is not None, cfg.guide.enabled),
        "guide": to_plain(cfg.guide) if cfg.guide.enabled else None,
        "packages": versions,
        "git_commit": commit,
    }


class EpisodeRecorder(Observer):
    """Per-slot buffers of the episodes in progress, written in place every step (a
    rollout observer, allocated when the rollout starts); ``episode(slot)`` views a
    finished one. With ``expert``, the policy is (or drives) a ``Labelled`` and its
    labels are kept; with ``guide``, it is a ``GuidedPolicy`` and its guide's values
    are kept."""

    def __init__(self, expert: bool = False, guide: bool = False):
        self.expert, self.guide = expert, guide

    def bind(self, sim: BatchSim, policy) -> None:
        self.guided = policy if self.guide else None
        self.policy = policy.driver if self.guide else policy
        n, t = sim.num_envs, sim.config.max_steps
        self.sim = sim
        self._levels = observation.crop_levels(sim.config.crop_pooling)
        stored = observation.encode({k: v[:1] for k, v in sim.obs.items()}, levels=self._levels)
        self.obs = {k: np.zeros((n, t + 1, *v.shape[1:]), v.dtype) for k, v in stored.items()}
        act_shape = () if sim.config.discrete_actions else (2,)
        self.actions = np.zeros((n, t, *act_shape), np.int64 if sim.config.discrete_actions else np.float32)
        self.rewards = np.zeros((n, t), np.float32)
        self.terminations = np.zeros((n, t), bool)
        self.truncations = np.zeros((n, t), bool)
        self.pose = np.zeros((n, t + 1, 3), np.float32)
        self.searched_m2 = np.zeros((n, t + 1), np.float32)
        self.coverage = np.zeros((n, t + 1), np.float32)
        self.world = np.zeros((n, t + 1), np.int32)
        self.artifacts_found = np.zeros((n, t + 1), np.int32)
        self.expert_action = np.full((n, t + 1, 2), np.nan, np.float32) if self.expert else None
        self.guide_values = np.full((n, t + 1, observation.GUIDE_DIM), np.nan, np.float32) if self.guide else None
        s = sim.store
        self._cell_m2 = s.res.astype(np.float64) ** 2
        self._reach = s.reachable_m2.astype(np.float64)
        c = sim.config
        self._limits = (np.array([c.v_min, -c.w_max]), np.array([c.v_max, c.w_max]))

    def _observe(self, obs: dict[str, np.ndarray], e: np.ndarray) -> None:
        """Record row ``sim.t`` (the observation and state) of slots ``e``."""
        sim = self.sim
        rows = (e, sim.t[e])
        observation.encode({k: v[e] for k, v in obs.items()}, self.obs, rows, self._levels)
        w = sim.world[e]
        self.pose[rows] = sim.pose[e]
        area = sim.searched_cells[e] * self._cell_m2[w]
        self.searched_m2[rows] = area
        self.coverage[rows] = np.where(self._reach[w] > 0, area / np.maximum(self._reach[w], 1e-12), 0.0)
        self.world[rows] = w
        self.artifacts_found[rows] = sim.artifacts_found[e]

    def started(self, slots, episodes, obs, sim: BatchSim) -> None:
        # the final observation's stay NaN: the expert and the guide are not asked there
        if self.expert:
            self.expert_action[slots] = np.nan
        if self.guide:
            self.guide_values[slots] = np.nan
        self._observe(obs, slots)

    def stepped(self, t_before, actions, obs, sim: BatchSim) -> None:
        e = np.flatnonzero(sim.active)
        rows = (e, t_before[e])
        a = np.asarray(actions)[e]
        self.actions[rows] = a if sim.config.discrete_actions else np.clip(a, *self._limits)
        self.rewards[rows] = sim.reward[e]
        self.terminations[rows] = sim.terminated[e]
        self.truncations[rows] = sim.truncated[e]
        if self.expert:
            self.expert_action[rows] = self.policy.labels[e]
        if self.guide:
            self.guide_values[rows] = self.guided.values[e]
        self._observe(obs, e)

    def episode(self, i: int, alpha: float, attrs: dict[str, Any]) -> Episode:
        """Slot i's finished episode as views of the buffers (contiguous: slot-major):
        valid until the slot is reset; ``copy_episode`` it to keep it longer."""
        n = int(self.sim.t[i])
        return Episode(
            observations={k: v[i, : n + 1] for k, v in self.obs.items()},
            actions=self.actions[i, :n],
            rewards=self.rewards[i, :n],
            terminations=self.terminations[i, :n],
            truncations=self.truncations[i, :n],
            infos={
                "pose": self.pose[i, : n + 1],
                "searched_m2": self.searched_m2[i, : n + 1],
                "coverage": self.coverage[i, : n + 1],
                "world": self.world[i, : n + 1],
                "alpha": np.full(n + 1, alpha, np.float32),
                "artifacts_found": self.artifacts_found[i, : n + 1],
                **({"expert_action": self.expert_action[i, : n + 1]} if self.expert else {}),
                **({"guide": self.guide_values[i, : n + 1]} if self.guide else {}),
            },
            attrs=attrs,
        )


def copy_episode(e: Episode) -> Episode:
    return Episode({k: v.copy() for k, v in e.observations.items()}, e.actions.copy(), e.rewards.copy(),
                   e.terminations.copy(), e.truncations.copy(), {k: v.copy() for k, v in e.infos.items()},
                   dict(e.attrs))


def _resume_problem(meta: dict[str, Any], cfg: CollectConfig) -> str | None:
    """Why the dataset of ``meta`` cannot be continued with ``cfg`` (None: it can)."""
    old = dict((meta.get("collection") or {}).get("config") or {})
    if isinstance(old.get("sim"), dict):  # collected before a setting existed: its old value
        old["sim"] = with_added(old["sim"])
    new = cfg.to_dict()
    if old and "fallback" not in old:  # collected before the fallback settings existed: the defaults
        old["fallback"] = to_plain(FallbackConfig())
    if old and "expert" not in old:  # collected before experts existed: none
        old["expert"] = None
    if old:  # collected before guides (none) or one of their settings (its old value) existed
        old["guide"] = to_plain(from_mapping(GuideConfig, saved_guide(old.get("guide")), "guide"))
    ignore = ("envs",)  # does not change the episodes
    diff = [k for k in sorted(set(old) | set(new)) if k not in ignore and old.get(k) != new.get(k)]
    if diff:
        return "its settings differ: " + ", ".join(f"{k}={old.get(k)!r} (dataset) vs {new.get(k)!r} (now)"
                                                    for k in diff[:4])
    banks = meta.get("world_banks") or [{}]
    if banks[0].get("sha256") != file_sha256(cfg.worlds):
        return f"the world bank {cfg.worlds!r} has changed since (its SHA-256 differs)"
    return None


def collect(cfg: CollectConfig, bank: WorldBank, out: str | os.PathLike, force: bool = False,
            on_episode: Callable[[dict[str, Any]], None] | None = None, argv: list[str] | None = None,
            consolidate: bool = True, resume: bool = False,
            on_plan: Callable[[int, int], None] | None = None) -> CollectResult:
    """Collect this shard's episodes of ``cfg`` on ``bank`` into the dataset folder ``out``.

    ``force`` replaces an existing dataset, but only once the new one is complete: if
    the collection fails or is interrupted the old one stays. ``resume`` continues an
    interrupted collection of the same settings at ``out`` from its committed episodes
    (episode j owns stream j, so the result equals an uninterrupted run); with nothing
    at ``out`` it starts one. ``on_plan(to_run, committed)`` is called before the run.
    ``KeyboardInterrupt`` is re-raised with a note saying what was kept.
    """
    t0 = time.perf_counter()
    out = check_folder(out, force, inputs=[cfg.worlds, cfg.checkpoint], resume=resume)
    check_collect_memory(cfg)
    todo = list(cfg.episode_range)
    if resume and is_dataset(out):
        meta = load_metadata(locate(out))
        problem = _resume_problem(meta, cfg)
        if problem:
            raise AutosearchError(f"cannot resume {str(out)!r}: {problem}; run it with the settings it was "
                                  "collected with, or start over with --force")
        if (meta.get("collection") or {}).get("complete") is True:  # nothing left to do: touch nothing
            files = locate(out)
            size = sum(p.stat().st_size for p in files.data.rglob("*") if p.is_file())
            return CollectResult(out, int(meta.get("total_episodes", 0)), 0, time.perf_counter() - t0, 0.0, 0.0, size,
                                 int(meta.get("total_steps", 0)), int(meta.get("total_episodes", 0)))
        note = {"command": list(argv if argv is not None else sys.argv), "git_commit": git_commit()}
        writer = DatasetWriter.resume(out, note)
        resumed_from = writer.total_episodes
        done = set(writer.committed_indices())
        todo = [j for j in todo if j not in done]
    else:
        resumed_from = None
        dataset_id = cfg.dataset_id or schema.default_dataset_id(out.name)
        writer = DatasetWriter(out, build_metadata(cfg, bank, dataset_id, argv), force=force)
    if on_plan is not None:
        on_plan(len(todo), writer.total_episodes)
    timing = {"write": 0.0, "last_end": time.perf_counter(), "last_cost": 0.0}
    pending: list[Episode] = []

    def flush() -> None:
        batch = pending[:]
        pending.clear()
        tw = time.perf_counter()
        writer.add(batch)
        done_at = time.perf_counter()
        timing["write"] += done_at - tw
        timing["last_cost"], timing["last_end"] = done_at - tw, done_at
        if on_episode is not None:
            for e in batch:
                on_episode(e.attrs)

    recorder = EpisodeRecorder(expert=cfg.expert is not None, guide=cfg.guide.enabled)

    def make_policy(sim: BatchSim):
        policy = build_policy(sim, cfg)
        if cfg.expert is not None:
            policy = Labelled(policy, build_policy(sim, cfg.expert_config()), sim.num_envs)
        if cfg.guide.enabled:  # the training's planner settings: the values a guided policy sees
            policy = GuidedPolicy(policy, FrontierGuide(sim, cfg.guide))
        return policy

    class Writing(Observer):
        """Hands finished episodes to the writer."""

        def finished(self, ends: list[EpisodeEnd], obs, sim) -> None:
            finished = []
            for e in ends:
                alpha = float(e.info["alpha"])
                attrs = {
                    "seed": cfg.seed, "episode_index": e.episode, "world": bank[e.world].name,
                    "method": cfg.method, "alpha": alpha, "searched_m2": float(e.stats["searched_m2"]),
                    "search_speed": float(e.stats["search_speed"]), "coverage": float(e.stats["coverage"]),
                    "collision": e.terminated,
                }
                finished.append(recorder.episode(e.slot, alpha, attrs))
            if time.perf_counter() - timing["last_end"] >= FLUSH_SPACING * timing["last_cost"]:
                pending.extend(finished)  # written now, straight from the buffers
                flush()
            else:
                pending.extend(copy_episode(e) for e in finished)  # their slots reset next

    env_steps = 0
    try:
        if todo:
            env_steps = run_episodes(bank, cfg.sim, todo, cfg.seed, cfg.envs, cfg=cfg, make_policy=make_policy,
                                     observers=[recorder, Writing()]).env_steps
        if pending:
            flush()
    except KeyboardInterrupt as exc:
        if writer.replacing:
            writer.abort()
            exc.add_note(f"{str(out)!r} was left as it was; the new collection was discarded (run it again to "
                         "replace the dataset)")
        else:
            if pending:
                flush()  # keep every finished episode
            exc.add_note(f"{writer.total_episodes} of {len(cfg.episode_range)} episodes are in {str(out)!r}; "
                         "continue with the same command and --resume")
        raise
    except BaseException:
        writer.abort()
        raise
    write_s = timing["write"]
    tf = time.perf_counter()
    try:
        writer.finish(consolidate=consolidate, complete=True)
    except BaseException:
        writer.abort()
        raise
    finish_s = time.perf_counter() - tf
    size = sum(p.stat().st_size for p in writer.files.data.rglob("*") if p.is_file())
    return CollectResult(out, writer.total_episodes, env_steps, time.perf_counter() - t0, write_s,
                         finish_s, size, writer.total_steps, resumed_from)
