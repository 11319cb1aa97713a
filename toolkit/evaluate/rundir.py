"""Run directories: ``episodes.csv``, ``curves.h5`` and ``manifest.json``.

- ``episodes.csv``: one row per episode, columns ``runner.COLUMNS``.
- ``curves.h5``: ``searched_m2`` float32 (episodes, max_steps + 1), the searched area
  after reset and after each step (NaN after the episode ended), row i = CSV row i;
  attributes ``dt`` and ``format``/``format_version``.
- ``manifest.json``: the resolved config, command line, seed, package versions, git
  commit, world bank SHA-256, wall time and env-steps.

The directory is written under a temporary name and renamed into place: a run is
either complete or absent. An existing run is replaced only with ``force``, and only
once the new one is complete.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
from importlib import metadata
from pathlib import Path
from typing import Any

import h5py

from toolkit.errors import AutosearchError
from toolkit.evaluate.config import EvalConfig
from toolkit.evaluate.runner import COLUMNS, EvalResult
from toolkit.worldgen.bank import file_sha256

CURVES_FORMAT = "autosearch.curves"
CURVES_VERSION = 1
_PACKAGES = ("numpy", "numba", "h5py", "scipy", "scikit-image", "autosearch")


def check_run_dir(path: str | os.PathLike, force: bool) -> Path:
    """Refuse a run directory that exists (unless ``force``) or whose parent is missing."""
    path = Path(path)
    if not path.parent.is_dir():
        raise AutosearchError(f"folder {str(path.parent)!r} does not exist: create it first or choose another --out")
    if path.exists() and not force:
        raise AutosearchError(f"run directory {str(path)!r} already exists: choose another --out or pass --force")
    if path.exists() and not path.is_dir():
        raise AutosearchError(f"{str(path)!r} is a file, not a run directory")
    return path


def git_commit() -> str | None:
    """The checkout's commit (with ``-dirty`` when it has changes), or None."""
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    return head.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def package_versions() -> dict[str, str]:
    out = {}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def write_run(path: str | os.PathLike, config: EvalConfig, result: EvalResult, force: bool = False,
              argv: list[str] | None = None) -> Path:
    """Write a complete run directory at ``path``."""
    path = check_run_dir(path, force)
    manifest: dict[str, Any] = {
        "config": config.to_dict(),
        "command": argv if argv is not None else sys.argv,
        "seed": config.seed,
        "packages": package_versions(),
        "git_commit": git_commit(),
        "world_bank_sha256": file_sha256(config.worlds),
        "episodes": len(result.rows),
        "env_steps": result.env_steps,
        "wall_s": result.seconds,
    }
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        with open(tmp / "episodes.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=COLUMNS)
            writer.writeheader()
            writer.writerows(result.rows)
        with h5py.File(tmp / "curves.h5", "w") as fh:
            fh.attrs["format"] = CURVES_FORMAT
            fh.attrs["format_version"] = CURVES_VERSION
            fh.attrs["dt"] = config.sim.dt
            fh.create_dataset("searched_m2", data=result.curves, compression="gzip", compression_opts=4)
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=2, sort_keys=True))
        os.chmod(tmp, 0o755)
        if path.exists():
            old = path.with_name(f".{path.name}.old")
            os.replace(path, old)
            os.replace(tmp, path)
            shutil.rmtree(old)
        else:
            os.replace(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return path
