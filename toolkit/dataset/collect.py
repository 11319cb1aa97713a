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
``infos/guide``, so behaviour cloning can teach a guided policy to follow it. With
decisions (``CollectConfig.decisions``) a step of the dataset is a planning decision
(``DecisionRecorder``). Finished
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

from toolkit.dataset import schema
from toolkit.dataset.config import CollectConfig, DecisionRecording, check_collect_memory
from toolkit.dataset.episode import Episode
from toolkit.dataset.files import load_metadata, locate
from toolkit.dataset.metadata import build_metadata
from toolkit.dataset.decision_recorder import DecisionRecorder
from toolkit.dataset.recorder import EpisodeRecorder, copy_episode
from toolkit.dataset.writer import DatasetWriter, check_folder, is_dataset
from toolkit.errors import AutosearchError
from toolkit.frontier.guide import GuideConfig, saved_guide
from toolkit.provenance import file_sha256, git_commit
from toolkit.rundir import owned
from toolkit.rollout.config import FallbackConfig
from toolkit.rollout.driver import EpisodeEnd, Observer, run_episodes
from toolkit.settings import from_mapping, to_plain
from toolkit.sim.config import with_added
from toolkit.worldgen.bank import WorldBank

#: A flush waits until this many times the previous flush's duration has passed since
#: it: frontier episodes that end together are written at once, and runs of many short
#: episodes (whose main_data.hdf5 rewrite grows with the episode count) spend at most
#: about 1/(1 + FLUSH_SPACING) of their time writing. Finished episodes wait in memory
#: for that long at most; Ctrl-C writes them before stopping.
FLUSH_SPACING = 10.0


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
    if old and "decisions" not in old:  # collected before decision datasets existed: steps
        old["decisions"] = to_plain(DecisionRecording())
    if old.get("method") == cfg.method and new["alpha_range"] is None:  # recorded before a no-alpha method's was null
        old["alpha_range"] = None
    ignore = ("envs",)  # does not change the episodes
    diff = [k for k in sorted(set(old) | set(new)) if k not in ignore and old.get(k) != new.get(k)]
    if diff:
        return "its settings differ: " + ", ".join(f"{k}={old.get(k)!r} (dataset) vs {new.get(k)!r} (now)"
                                                    for k in diff[:4])
    banks = meta.get("world_banks") or [{}]
    if banks[0].get("sha256") != file_sha256(cfg.worlds):
        return f"the world bank {cfg.worlds!r} has changed since (its SHA-256 differs)"
    return None


class Flushing(Observer):
    """Hands finished episodes from the recorder to the writer: at once, or when
    flushes get expensive, within ``FLUSH_SPACING`` times the last flush's duration
    (``pending`` holds copies until then)."""

    def __init__(self, cfg: CollectConfig, bank: WorldBank, writer: DatasetWriter,
                 recorder: EpisodeRecorder | DecisionRecorder,
                 on_episode: Callable[[dict[str, Any]], None] | None = None):
        self.cfg, self.bank, self.writer, self.recorder, self.on_episode = cfg, bank, writer, recorder, on_episode
        self.pending: list[Episode] = []
        self.write_s = 0.0
        self._last_end = time.perf_counter()
        self._last_cost = 0.0

    def finished(self, ends: list[EpisodeEnd], obs, sim) -> None:
        cfg = self.cfg
        finished = []
        for e in ends:
            alpha = float(e.info["alpha"])
            attrs = {
                "seed": cfg.seed, "episode_index": e.episode, "world": self.bank[e.world].name,
                "method": cfg.method, "alpha": alpha, "searched_m2": float(e.stats["searched_m2"]),
                "search_speed": float(e.stats["search_speed"]), "coverage": float(e.stats["coverage"]),
                "collision": e.terminated,
            }
            finished.append(self.recorder.episode(e.slot, alpha, attrs))
        if time.perf_counter() - self._last_end >= FLUSH_SPACING * self._last_cost:
            self.pending.extend(finished)  # written now, straight from the buffers
            self.flush()
        else:
            self.pending.extend(copy_episode(e) for e in finished)  # their slots reset next

    def flush(self) -> None:
        """Write every pending episode."""
        if not self.pending:
            return
        batch, self.pending = self.pending, []
        tw = time.perf_counter()
        self.writer.add(batch)
        done_at = time.perf_counter()
        self.write_s += done_at - tw
        self._last_cost, self._last_end = done_at - tw, done_at
        if self.on_episode is not None:
            for e in batch:
                self.on_episode(e.attrs)


def _dataset_size(files) -> int:
    return sum(p.stat().st_size for p in files.data.rglob("*") if p.is_file())


def collect(cfg: CollectConfig, bank: WorldBank | None, out: str | os.PathLike, force: bool = False,
            on_episode: Callable[[dict[str, Any]], None] | None = None, argv: list[str] | None = None,
            consolidate: bool = True, resume: bool = False,
            on_plan: Callable[[int, int], None] | None = None) -> CollectResult:
    """Collect this shard's episodes of ``cfg`` on ``bank`` (None: ``cfg``'s worlds,
    loaded once every refusal has passed) into the dataset folder ``out``.

    ``force`` replaces an existing dataset, but only once the new one is complete: if
    the collection fails or is interrupted the old one stays. ``resume`` continues an
    interrupted collection of the same settings at ``out`` from its committed episodes
    (episode j owns stream j, so the result equals an uninterrupted run); with nothing
    at ``out`` it starts one. ``on_plan(to_run, committed)`` is called before the run.
    ``KeyboardInterrupt`` is re-raised with a note saying what was kept.
    """
    check_folder(out, force, inputs=[cfg.worlds, cfg.checkpoint], resume=resume)
    with owned(out, "dataset folder"):  # one writer: a second collect into it is refused at once
        return _collect(cfg, bank, out, force, on_episode, argv, consolidate, resume, on_plan)


def _collect(cfg: CollectConfig, bank: WorldBank | None, out: str | os.PathLike, force: bool, on_episode,
             argv: list[str] | None, consolidate: bool, resume: bool, on_plan) -> CollectResult:
    t0 = time.perf_counter()
    out = check_folder(out, force, inputs=[cfg.worlds, cfg.checkpoint], resume=resume)  # again, now that it is ours
    meta = load_metadata(locate(out)) if resume and is_dataset(out) else None
    dataset_id = schema.folder_dataset_id(out.name, cfg.dataset_id) if meta is None else None
    check_collect_memory(cfg)
    todo = list(cfg.episode_range)
    if meta is not None:
        problem = _resume_problem(meta, cfg)
        if problem:
            raise AutosearchError(f"cannot resume {str(out)!r}: {problem}; run it with the settings it was "
                                  "collected with, or start over with --force")
        if (meta.get("collection") or {}).get("complete") is True:  # nothing left to do: touch nothing
            return CollectResult(out, int(meta.get("total_episodes", 0)), 0, time.perf_counter() - t0, 0.0, 0.0,
                                 _dataset_size(locate(out)), int(meta.get("total_steps", 0)),
                                 int(meta.get("total_episodes", 0)))
    bank = cfg.load_worlds() if bank is None else bank
    if meta is not None:
        writer = DatasetWriter.resume(out, {"command": list(argv if argv is not None else sys.argv),
                                            "git_commit": git_commit()})
        resumed_from = writer.total_episodes
        done = set(writer.committed_indices())
        todo = [j for j in todo if j not in done]
    else:
        resumed_from = None
        writer = DatasetWriter(out, build_metadata(cfg, bank, dataset_id, argv), force=force)
    if on_plan is not None:
        on_plan(len(todo), writer.total_episodes)
    recorder = (DecisionRecorder() if cfg.decisions.enabled else
                EpisodeRecorder(expert=cfg.expert is not None, guide=cfg.guide.enabled))
    flushing = Flushing(cfg, bank, writer, recorder, on_episode)
    env_steps = 0
    try:
        if todo:
            # the registry builds the method with its expert's labels and guide's values
            env_steps = run_episodes(bank, cfg.sim, todo, cfg.seed, cfg.envs, cfg=cfg,
                                     observers=[recorder, flushing]).env_steps
        flushing.flush()
    except KeyboardInterrupt as exc:
        if writer.replacing:
            writer.abort()
            exc.add_note(f"{str(out)!r} was left as it was; the new collection was discarded (run it again to "
                         "replace the dataset)")
        else:
            flushing.flush()  # keep every finished episode
            exc.add_note(f"{writer.total_episodes} of {len(cfg.episode_range)} episodes are in {str(out)!r}; "
                         "continue with the same command and --resume")
        raise
    except BaseException:
        writer.abort()
        raise
    tf = time.perf_counter()
    try:
        writer.finish(consolidate=consolidate, complete=True)
    except BaseException:
        writer.abort()
        raise
    finish_s = time.perf_counter() - tf
    return CollectResult(out, writer.total_episodes, env_steps, time.perf_counter() - t0, flushing.write_s,
                         finish_s, _dataset_size(writer.files), writer.total_steps, resumed_from)
