"""Merge datasets (e.g. shards collected on different machines) into one, by copy.

Sources must share the simulator config and spaces. Shards of one run (same seed,
policy, worlds, episode count) are joined in the run's episode order (``episode_index``)
and may not overlap, so merging every shard of a run gives the episodes of one
unsharded run; other datasets are concatenated in the order given. Episodes are copied
chunk by chunk without recompression; world indices in ``infos/world`` are remapped to
the merged world list. The output folder is built under a temporary name and renamed
into place: it is complete or absent.
"""

from __future__ import annotations

import dataclasses
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.dataset import schema
from toolkit.dataset.files import DatasetFiles, data_size_mb, write_json_atomic
from toolkit.dataset.reader import RolloutReader
from toolkit.dataset.validate import check_episode
from toolkit.dataset.writer import LIBVER, check_folder, create_array
from toolkit.errors import AutosearchError
from toolkit.h5file import new_hdf5
from toolkit.provenance import code_permalink, git_commit, package_versions
from toolkit.rundir import output_dir
from toolkit.sim.config import with_added

_RUN_KEYS = ("seed", "policy", "sim_config", "worlds", "world_banks")


@dataclasses.dataclass
class MergeResult:
    path: Path
    episodes: int
    steps: int
    sources: int
    shards_of_one_run: bool


def _run_key(meta: dict[str, Any]) -> tuple:
    c = meta.get("collection") or {}
    meta = {**meta, "sim_config": with_added(meta.get("sim_config"))}  # shards from either side of a new setting
    return tuple(repr(meta.get(k)) for k in _RUN_KEYS) + (c.get("episodes_planned"),)


def _world_ids(meta: dict[str, Any]) -> list[tuple[str, str]]:
    banks = meta.get("world_banks") or []
    out = []
    for w in meta.get("worlds") or []:
        b = w.get("bank", 0)
        out.append((w["name"], banks[b]["sha256"] if 0 <= b < len(banks) else ""))
    return out


def check_compatible(readers: Sequence[RolloutReader]) -> None:
    first = readers[0]
    for r in readers[1:]:
        for key in ("observation_space", "action_space", "sim_config", "decisions"):
            a, b = first.metadata.get(key), r.metadata.get(key)
            if key == "sim_config":  # a dataset from before a setting existed has its old value
                a, b = with_added(a), with_added(b)
            if key == "decisions":
                a, b = schema.decision_settings(a), schema.decision_settings(b)
            if a != b:
                diff = ""
                if key == "sim_config":
                    diff = ": " + ", ".join(f"{k}={a.get(k)!r} vs {b.get(k)!r}" for k in sorted(set(a) | set(b))
                                            if a.get(k) != b.get(k))
                raise AutosearchError(f"cannot merge {str(first.files.root)!r} and {str(r.files.root)!r}: their "
                                      f"{key} differ{diff}; merge only datasets of one simulator config (and, "
                                      "for decisions, one selector's settings)")
    guided = [r for r in readers if r.guide is not None]
    for r in guided[1:]:
        if r.guide != guided[0].guide:  # their infos/guide would mean different things
            raise AutosearchError(f"cannot merge {str(guided[0].files.root)!r} and {str(r.files.root)!r}: their guide "
                                  f"settings differ ({guided[0].guide} vs {r.guide}); merge datasets collected "
                                  "with one --guide setting")


def merge_datasets(sources: Sequence[str | os.PathLike], out: str | os.PathLike, dataset_id: str | None = None,
                   description: str | None = None, force: bool = False,
                   on_episode: Callable[[int], None] | None = None) -> MergeResult:
    """Copy the episodes of ``sources`` into a new dataset folder ``out``."""
    if not sources:
        raise AutosearchError("give at least one dataset folder to merge")
    out = Path(out)
    readers = [RolloutReader(s) for s in sources]
    try:
        roots = [r.files.root.resolve() for r in readers]
        if len(set(roots)) != len(roots):
            raise AutosearchError("the same dataset folder is given twice: merge each source once")
        check_folder(out, force, inputs=roots)
        dataset_id = schema.folder_dataset_id(out.name, dataset_id)
        check_compatible(readers)
        one_run = len(readers) > 1 and len({_run_key(r.metadata) for r in readers}) == 1
        plan = _plan(readers, one_run)
        worlds, banks, remaps = _merge_worlds(readers)
        meta = _metadata(readers, dataset_id, description, one_run, plan, worlds, banks)
        size = sum(r.files.main.stat().st_size for r in readers) + (1 << 20)
        with output_dir(out) as tmp:
            files = DatasetFiles(tmp)
            files.data.mkdir()
            steps = 0
            with new_hdf5(files.main, size, "the merged dataset", libver=LIBVER) as dst:
                for k, (src_i, src_k) in enumerate(plan):
                    r = readers[src_i]
                    _check_source(r, src_k)
                    r.file.copy(r.group(src_k), dst, name=f"episode_{k}")
                    g = dst[f"episode_{k}"]
                    g.attrs["id"] = k
                    steps += int(g.attrs["total_steps"])
                    remap = remaps[src_i]
                    if remap is not None and "world" in g.get("infos", {}):
                        world = g["infos/world"][()]
                        del g["infos/world"]
                        create_array(g, "infos/world", remap[world].astype(np.int32))
                    if on_episode is not None:
                        on_episode(k)
            meta.update(total_episodes=len(plan), total_steps=steps)
            meta["dataset_size"] = data_size_mb(files)
            write_json_atomic(files.metadata, meta)
    finally:
        for r in readers:
            r.close()
    return MergeResult(out, len(plan), steps, len(readers), one_run)


def _check_source(r: RolloutReader, k: int) -> None:
    """Refuse to copy an episode that breaks a rule of the format (lengths, dtypes,
    bounds, a chunk whose checksum fails): a merge must not pass damage on."""
    problems = check_episode(r.group(k), k, r.observation_space, r.action_space, len(r.metadata.get("worlds") or []),
                             r.metadata, max_problems=3)
    if problems:
        raise AutosearchError(f"cannot merge {str(r.files.root)!r}: {problems[0]}"
                              + (f" (and {len(problems) - 1} more problem(s))" if len(problems) > 1 else "")
                              + "; run 'autosearch dataset validate' on it, and leave it out or re-collect it")


def _plan(readers: Sequence[RolloutReader], one_run: bool) -> list[tuple[int, int]]:
    """(source, episode) pairs in output order."""
    pairs = [(i, k) for i, r in enumerate(readers) for k in range(len(r))]
    if not one_run:
        return pairs
    index = {}
    for i, k in pairs:
        j = readers[i].group(k).attrs.get("episode_index")
        if j is None:
            raise AutosearchError(f"episode_{k} of {str(readers[i].files.root)!r} has no episode_index: "
                                  "it cannot be ordered among the shards of its run")
        j = int(j)
        if j in index:
            other = readers[index[j][0]].files.root
            raise AutosearchError(f"episode_index {j} is in both {str(other)!r} and {str(readers[i].files.root)!r}: "
                                  "these shards overlap (the same --shard collected twice?); merge distinct shards")
        index[j] = (i, k)
    return [index[j] for j in sorted(index)]


def _merge_worlds(readers: Sequence[RolloutReader]):
    """The union of the sources' worlds and banks, and per source an index remap (None: identity)."""
    banks: list[dict[str, Any]] = []
    worlds: list[dict[str, Any]] = []
    seen: dict[tuple[str, str], int] = {}
    remaps = []
    for r in readers:
        src_banks = r.metadata.get("world_banks") or []
        ids = _world_ids(r.metadata)
        remap = np.zeros(max(len(ids), 1), np.int32)
        for w_i, (entry, key) in enumerate(zip(r.metadata.get("worlds") or [], ids)):
            if key not in seen:
                b = entry.get("bank", 0)
                bank = src_banks[b] if 0 <= b < len(src_banks) else {"file": "?", "sha256": key[1]}
                b_new = next((i for i, x in enumerate(banks) if x["sha256"] == bank["sha256"]), None)
                if b_new is None:
                    banks.append(dict(bank))
                    b_new = len(banks) - 1
                seen[key] = len(worlds)
                worlds.append({**entry, "bank": b_new})
            remap[w_i] = seen[key]
        remaps.append(None if np.array_equal(remap[: len(ids)], np.arange(len(ids))) else remap)
    return worlds, banks, remaps


def _metadata(readers, dataset_id, description, one_run, plan, worlds, banks) -> dict[str, Any]:
    metas = [r.metadata for r in readers]
    base = dict(metas[0])
    same = lambda key: all(m.get(key) == metas[0].get(key) for m in metas)  # noqa: E731
    base["dataset_id"] = dataset_id
    base["minari_version"] = schema.MINARI_VERSION
    sources = [{"dataset_id": m.get("dataset_id"), "path": str(r.files.root), "episodes": m.get("total_episodes"),
                "seed": m.get("seed"), "method": (m.get("policy") or {}).get("method"),
                "shard": (m.get("collection") or {}).get("shard"),
                "complete": (m.get("collection") or {}).get("complete")} for m, r in zip(metas, readers)]
    if not same("policy"):
        base["policy"] = {"method": "mixed", "sources": [m.get("policy") for m in metas]}
        base["algorithm_name"] = "mixed"
    if not same("seed"):
        base["seed"] = None
    base["worlds"], base["world_banks"] = worlds, banks
    # only what every source recorded (a dataset from before an info field lacks it)
    base["info_fields"] = {k: v for k, v in (base.get("info_fields") or {}).items()
                           if all(k in (m.get("info_fields") or {}) for m in metas)}
    base["guide"] = base.get("guide") if "guide" in base["info_fields"] else None
    for key in ("author", "author_email"):
        base[key] = sorted({a for m in metas for a in (m.get(key) or [])})
    if not same("env_spec"):  # no one env reproduces them all (other worlds or settings)
        base.pop("env_spec", None)
    c0 = metas[0].get("collection") or {}
    if one_run:
        planned = c0.get("episodes_planned")
        indices = sorted(int(readers[i].group(k).attrs["episode_index"]) for i, k in plan)
        complete = indices == list(range(planned or 0))
    else:
        planned = sum(int(m.get("total_episodes", 0)) for m in metas)
        complete = all((m.get("collection") or {}).get("complete") for m in metas)
    base["collection"] = {"episodes_planned": planned, "shard": None, "complete": complete,
                          "merged_from": sources, "shards_of_one_run": one_run,
                          "command": list(sys.argv)}
    base["description"] = description or (
        f"merge of {len(metas)} datasets: " + "; ".join(str(m.get("description", m.get("dataset_id"))) for m in metas))
    commit = git_commit()
    base["packages"], base["git_commit"] = package_versions(), commit
    base.pop("code_permalink", None)
    link = code_permalink(commit)
    if link:
        base["code_permalink"] = link
    return base
