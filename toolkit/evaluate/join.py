"""``join_shards``: the run folders of an evaluation's shards (``eval --shard I/M``, one
per machine) joined into the run folder one machine would have written.

Episode j keeps its world and random streams whichever shard runs it, so the joined
``episodes.csv`` is byte for byte the unsharded run's: its rows are the shards' rows,
verbatim, in the unsharded order (world in bank order, then episode), and
``curves.h5`` holds the same rows in the same order. The shards must be every one of
the M shards of one run: the same resolved config but for the shard, the same world
bank (SHA-256), checkpoint and method code.
"""

from __future__ import annotations

import csv
import io
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.evaluate.rundir import write_curves
from toolkit.provenance import provenance
from toolkit.rundir import CURVES, EPISODES, check_output, is_run, output_dir, owned, read_run, write_manifest

#: Manifest entries every shard of one run must share.
_SAME = ("world_bank_sha256", "checkpoint_sha256", "method_source", "label", "seed")


def _config_without_shard(manifest: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in (manifest.get("config") or {}).items() if k != "shard"}


def check_shards(paths: Sequence[str | os.PathLike]) -> list:
    """The shards' runs ordered by shard index, refusing anything that is not every
    shard of one evaluation."""
    if not paths:
        raise AutosearchError("eval-join needs the run folders of the shards")
    runs = [read_run(p) for p in paths]
    for r in runs:
        if r.kind != "eval":
            raise AutosearchError(f"{str(r.path)!r} is a run of kind {r.kind!r}: eval-join takes evaluation runs")
        if "shard" not in r.manifest.get("config", {}):
            raise AutosearchError(f"{str(r.path)!r} was not run as a shard (its config has no shard): nothing to join")
    first = runs[0]
    for r in runs[1:]:
        if _config_without_shard(r.manifest) != _config_without_shard(first.manifest):
            a, b = _config_without_shard(first.manifest), _config_without_shard(r.manifest)
            keys = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            raise AutosearchError(f"{str(r.path)!r} and {str(first.path)!r} are shards of different runs (their "
                                  f"settings differ: {', '.join(keys)}): join the shards of one run")
        for key in _SAME:
            if r.manifest.get(key) != first.manifest.get(key):
                raise AutosearchError(f"{str(r.path)!r} and {str(first.path)!r} differ in {key}: join the shards of "
                                      "one run")
    shards = [tuple(r.manifest["config"]["shard"]) for r in runs]
    m = shards[0][1]
    if any(s[1] != m for s in shards):
        raise AutosearchError(f"the runs were split into different numbers of shards ({sorted({s[1] for s in shards})}): "
                              "join the shards of one run")
    have = sorted(s[0] for s in shards)
    if have != list(range(m)):
        missing = sorted(set(range(m)) - set(have))
        twice = sorted({i for i in have if have.count(i) > 1})
        what = (f"shard(s) {', '.join(f'{i}/{m}' for i in missing)} missing" if missing else "") + \
            ("; " if missing and twice else "") + (f"shard(s) {', '.join(f'{i}/{m}' for i in twice)} given twice" if twice else "")
        raise AutosearchError(f"cannot join: {what}; give each of the {m} shards once")
    return [runs[i] for i in np.argsort([s[0] for s in shards], kind="stable")]


def _rows(path: Path) -> tuple[str, list[tuple[str, list[str]]]]:
    """episodes.csv as (header line, [(line, fields)]), lines verbatim."""
    with open(path / EPISODES, newline="") as fh:
        lines = fh.read().splitlines(keepends=True)
    return lines[0], [(line, next(csv.reader(io.StringIO(line)))) for line in lines[1:]]


def join_shards(paths: Sequence[str | os.PathLike], out: str | os.PathLike, force: bool = False,
                argv: list[str] | None = None) -> Path:
    """Join the shards' run folders ``paths`` into the run folder ``out``; return it."""
    runs = check_shards(paths)
    out = check_output(out, force=force, inputs=[r.path for r in runs], replaceable=is_run, what="run folder")
    with owned(out, "run folder"):
        check_output(out, force=force, inputs=[r.path for r in runs], replaceable=is_run, what="run folder")
        _join_into(runs, out, argv)
    return out


def _join_into(runs: list, out: Path, argv: list[str] | None) -> None:
    header, rows, curves = None, [], {}
    for r in runs:
        h, body = _rows(r.path)
        if header is not None and h != header:
            raise AutosearchError(f"{str(r.path)!r} has other episodes.csv columns than the other shards: rerun it")
        header = h
        rows += body
        for name, arr in r.curves.items():
            curves.setdefault(name, []).append(arr)
    columns = next(csv.reader(io.StringIO(header)))
    world, episode = columns.index("world"), columns.index("episode")
    eps = np.array([int(f[episode]) for _, f in rows], np.int64)
    if len(set(eps.tolist())) != len(eps):
        raise AutosearchError("the shards hold an episode twice: they are not the shards of one run")
    n_worlds = len({f[world] for _, f in rows})
    order = np.lexsort((eps, eps % n_worlds))  # the unsharded order: world j mod W, then j
    joined = {name: np.concatenate(parts)[order] for name, parts in curves.items()}
    first = runs[0].manifest
    manifest = {k: v for k, v in first.items() if k not in ("format", "format_version")}
    manifest.update({
        "config": {**first["config"], "shard": [0, 1]},
        "command": argv if argv is not None else sys.argv,
        **provenance(),
        "episodes": len(rows),
        "env_steps": sum(int(r.manifest.get("env_steps", 0)) for r in runs),
        "wall_s": sum(float(r.manifest.get("wall_s", 0.0)) for r in runs),
        "joined_from": [{"path": str(r.path), "shard": r.manifest["config"]["shard"],
                         "git_commit": r.manifest.get("git_commit"), "wall_s": r.manifest.get("wall_s")} for r in runs],
    })
    with output_dir(out) as tmp:
        with open(tmp / EPISODES, "w", newline="") as fh:
            fh.write(header)
            fh.writelines(rows[i][0] for i in order)
        if joined:
            write_curves(tmp / CURVES, runs[0].dt, joined)
        write_manifest(tmp, manifest)
