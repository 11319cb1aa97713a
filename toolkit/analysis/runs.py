"""Run folders as the analysis needs them: read and checked once (kind, method, the
columns and simulator settings the metrics use, and every value they hold:
``checks``), labelled, with their provenance.

Every refusal is one ``AutosearchError`` line naming the run and what to give instead.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.analysis.checks import check_columns, check_curves, check_sim
from toolkit.errors import AutosearchError
from toolkit.methods import get_method, method_names
from toolkit.provenance import file_sha256
from toolkit.rundir import CURVES, EPISODES, MANIFEST, Run, read_run
from toolkit.sim.config import with_added

#: Columns of an evaluation's episodes.csv that the analysis reads (toolkit.evaluate.runner.COLUMNS).
EVAL_COLUMNS = ("method", "alpha", "world", "episode", "searched_m2", "time_s", "coverage", "collisions")
#: Columns of a training run's episodes.csv (one row per finished training episode).
TRAIN_COLUMNS = ("episode", "iteration", "env_steps", "wall_s", "world", "level", "search_speed", "search_rate",
                 "searched_m2", "coverage", "collision", "steps")
#: Simulator settings of the manifest that the metrics use (budget and physical bound).
SIM_KEYS = ("max_steps", "dt", "camera_range", "v_max")
#: Short names of methods for legends and tables.
SHORT = {"camera-frontier": "CFE", "map-frontier": "MFE", "oracle-camera-frontier": "oracle CFE",
         "oracle-map-frontier": "oracle MFE", "random": "random", "ppo": "DRL (PPO)",
         "ppo-safe": "DRL (PPO) + safety stop", "ppo-fallback": "DRL (PPO) + CFE fallback",
         "guide-follower": "guide follower"}
_KINDS = {"eval": "an evaluation run ('autosearch eval')", "train": "a training run ('autosearch train')"}


def short(method: str) -> str:
    return SHORT.get(method, method)


@dataclasses.dataclass
class AnalysisRun:
    """A checked run folder.

    Attributes:
        run: the folder read back (``toolkit.rundir.Run``).
        label: the path as the user gave it (names the run in legends and tables).
        sim: the manifest's resolved simulator config (has every key of ``SIM_KEYS``).
    """

    run: Run
    label: str
    sim: dict[str, Any]

    @property
    def kind(self) -> str:
        return self.run.kind

    @property
    def method(self) -> str:
        # A training run's episodes are the learned policy's.
        return self.run.method or ("ppo" if self.kind == "train" else "")

    @property
    def display(self) -> str:
        """What tables and legends call the run's method: the label it was run with
        (``eval --label``, e.g. "BC only"), else the method."""
        return str(self.run.manifest.get("label") or self.method)

    @property
    def alpha(self) -> tuple[float, float] | None:
        """The run's alpha setting (lo, hi): drawn uniformly per episode, fixed where
        lo == hi; None for a method without an alpha (the registry says so, or, for a
        method this toolkit does not know, no episode recorded one)."""
        if self.method in method_names():
            if not get_method(self.method).uses_alpha:
                return None
        elif not np.isfinite(self.run.columns.get("alpha", np.array([np.nan]))).any():
            return None
        given = self.run.manifest.get("config", {}).get("alpha_range")
        if given is not None:
            return float(given[0]), float(given[1])
        a = self.run.columns["alpha"]
        a = a[np.isfinite(a)]
        return float(a.min()), float(a.max())

    @property
    def worlds(self) -> list[str]:
        """World names in order of first appearance."""
        return list(dict.fromkeys(self.run.columns["world"].tolist()))


def load_run(path: str | os.PathLike, kind: str, command: str, methods: Collection[str] | None = None) -> AnalysisRun:
    """Read the run folder ``path`` and check that ``command`` can use it: its kind, its
    method (one of ``methods`` when given), its columns, its simulator settings."""
    run = read_run(path)
    label = str(path)
    if run.kind != kind:
        what = _KINDS.get(run.kind, f"a run of kind {run.kind!r}")
        hint = (" (give evaluation runs with --reference)" if command == "plot fig8" and run.kind == "eval" else "")
        raise AutosearchError(f"{label!r} is {what}: {command} takes {_KINDS[kind]}{hint}")
    if methods is not None and run.method not in methods:
        raise AutosearchError(f"{label!r} is a run of method {run.method!r}: {command} takes runs of "
                              f"{' and '.join(methods)}")
    need = EVAL_COLUMNS if kind == "eval" else TRAIN_COLUMNS
    missing = [c for c in need if c not in run.columns]
    if missing:
        raise AutosearchError(f"{label!r}: {EPISODES} lacks the column(s) {', '.join(missing)}: it was not written "
                              "by this toolkit's format, rerun the command that made it")
    if len(run) == 0:
        raise AutosearchError(f"{label!r} has no episodes: nothing to analyse")
    sim = run.manifest.get("config", {}).get("sim")
    if not isinstance(sim, dict) or any(k not in sim for k in SIM_KEYS):
        raise AutosearchError(f"{label!r}: {MANIFEST} lacks config.sim with {', '.join(SIM_KEYS)}: rerun the command "
                              "that made it")
    sim = with_added(sim)  # a run from before a setting existed had its old value
    check_sim(sim, label)
    check_columns(run, kind, sim, label)
    check_curves(run, sim, label)
    return AnalysisRun(run, label, sim)


def load_runs(paths: Sequence[str | os.PathLike], kind: str, command: str,
              methods: Collection[str] | None = None) -> list[AnalysisRun]:
    """:func:`load_run` for each path (at least one; none twice)."""
    if not paths:
        raise AutosearchError(f"{command} needs at least one run folder")
    seen: dict[Path, str] = {}
    for p in paths:
        key = Path(p).resolve()
        if key in seen:
            raise AutosearchError(f"run folder {str(p)!r} is given twice: give each run once")
        seen[key] = str(p)
    return [load_run(p, kind, command, methods) for p in paths]


def run_provenance(r: AnalysisRun) -> dict[str, Any]:
    """What names an input: its path, kind, method, git commit, seed and the SHA-256 of
    its files (episodes.csv, manifest.json, curves.h5 where present)."""
    files = [EPISODES, MANIFEST] + ([CURVES] if (r.run.path / CURVES).exists() else [])
    return {"path": r.label, "kind": r.kind, "method": r.method, "git_commit": r.run.manifest.get("git_commit"),
            "seed": r.run.manifest.get("seed", r.run.manifest.get("config", {}).get("seed")),
            "episodes": len(r.run), "sha256": {f: file_sha256(r.run.path / f) for f in files}}


def world_kinds(r: AnalysisRun) -> dict[str, str]:
    """World name -> kind (``subt-urban``, ``tunnel``, ...) from the world bank the run
    recorded, when that file is still there with the same SHA-256; else {} (the
    analysis runs on the folders alone, so a missing bank only loses the grouping)."""
    from toolkit.worldgen.bank import WorldBank

    cfg = r.run.manifest.get("config", {})
    bank, sha = cfg.get("worlds"), r.run.manifest.get("world_bank_sha256")
    if not bank or not sha:
        return {}
    path = Path(bank)
    candidates = [path] if path.is_absolute() else [Path.cwd() / path, Path(__file__).resolve().parents[2] / path]
    for p in candidates:
        key = (str(p.resolve()), sha)
        if key not in _KIND_CACHE:
            try:
                ok = p.is_file() and file_sha256(p) == sha
                _KIND_CACHE[key] = {e["name"]: str(e.get("kind", "")) for e in WorldBank.index(p)} if ok else None
            except (OSError, AutosearchError):
                _KIND_CACHE[key] = None
        if _KIND_CACHE[key] is not None:
            return dict(_KIND_CACHE[key])
    return {}


# (bank path, SHA-256) -> kinds: a report reads the same bank for many runs.
_KIND_CACHE: dict[tuple[str, str], dict[str, str] | None] = {}
