"""Provenance of every output: the git commit of the code, package versions and the
SHA-256 of input files. One place, so run folders, datasets and world banks record the
same facts the same way."""

from __future__ import annotations

import hashlib
import os
import re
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


def _git(*args: str) -> str | None:
    """The output of ``git ARGS`` in the toolkit's checkout, or None (no git, not a
    checkout, a setting that is not there)."""
    root = Path(__file__).resolve().parents[1]
    try:
        done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    return done.stdout.strip()


def git_commit() -> str | None:
    """The checkout's commit (with ``-dirty`` when tracked files changed), or None
    outside a git checkout or without git."""
    head = _git("rev-parse", "HEAD")
    dirty = _git("status", "--porcelain", "--untracked-files=no")
    if head is None or dirty is None:
        return None
    return head + ("-dirty" if dirty else "")


#: A remote as git prints it: https://host/owner/repo(.git), ssh://git@host/owner/repo, git@host:owner/repo.
_REMOTE = re.compile(r"(?:https?://(?:[^@/]+@)?|ssh://(?:[^@/]+@)?|[^@/:]+@)([^/:]+)[:/](.+?)(?:\.git)?/?")


def code_permalink(commit: str | None) -> str | None:
    """A browsable URL of the code at ``commit`` from the checkout's ``origin`` remote,
    or None where there is none to give: no remote, a local one, or a commit with
    uncommitted changes (the code that ran is at no URL)."""
    url = _git("remote", "get-url", "origin")
    m = _REMOTE.fullmatch(url or "")
    if not m or not commit or commit.endswith("-dirty"):
        return None
    return f"https://{m[1]}/{m[2]}/tree/{commit}"


def git_identity() -> tuple[str | None, str | None]:
    """(name, email) from git's ``user.name`` and ``user.email`` (None where unset)."""
    return _git("config", "user.name") or None, _git("config", "user.email") or None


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
