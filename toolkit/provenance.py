"""Provenance of every output: the git commit of the code, package versions and the
SHA-256 of input files. One place, so run folders, datasets and world banks record the
same facts the same way."""

from __future__ import annotations

import hashlib
import os
import subprocess
from importlib import metadata
from pathlib import Path

#: Packages whose versions change results (recorded in run folders and datasets).
PACKAGES = ("numpy", "numba", "h5py", "scipy", "scikit-image", "torch", "rsl-rl-lib", "autosearch")


def file_sha256(path: str | os.PathLike) -> str:
    """SHA-256 of a file's bytes (names a bank, a checkpoint or a source file)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def git_commit() -> str | None:
    """The checkout's commit (with ``-dirty`` when tracked files changed), or None
    outside a git checkout or without git."""
    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    return head.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def package_versions(names: tuple[str, ...] = PACKAGES) -> dict[str, str]:
    """Installed versions of ``names`` (missing packages left out)."""
    out = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def provenance() -> dict[str, object]:
    """``{"git_commit": ..., "packages": {...}}`` for a manifest."""
    return {"git_commit": git_commit(), "packages": package_versions()}
