"""The numba cache folder is keyed by the sources, so a kernel never runs stale code of
a function it calls from another module (numba keys a cache entry on one file only)."""

import os
import shutil
import subprocess
import sys

from tests.conftest import REPO


def test_cache_folder_is_named_by_the_source_digest(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    code = "import toolkit, numba; print(numba.config.CACHE_DIR); print(toolkit.source_digest())"
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=REPO, capture_output=True, text=True, check=True)
    cache_dir, digest = out.stdout.split()
    assert cache_dir == str(tmp_path / "autosearch" / "numba" / digest)


def test_digest_changes_with_any_numba_source_file(tmp_path):
    copy = tmp_path / "toolkit"
    shutil.copytree(REPO / "toolkit", copy, ignore=shutil.ignore_patterns("__pycache__"))
    code = "import toolkit; print(toolkit.source_digest())"

    def digest():
        env = dict(os.environ, PYTHONPATH=str(tmp_path), NUMBA_CACHE_DIR=str(tmp_path / "c"))
        return subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path, capture_output=True, text=True,
                              check=True).stdout.strip()

    before = digest()
    with open(copy / "rl" / "config.py", "a") as fh:  # no numba in it: the compiled code is the same
        fh.write("\n# changed\n")
    assert digest() == before
    with open(copy / "frontier" / "costmap.py", "a") as fh:  # numba kernels
        fh.write("\n# changed\n")
    assert digest() != before


def test_a_cache_folder_inherited_from_autosearch_is_recomputed(tmp_path):
    # A child process gets the parent's NUMBA_CACHE_DIR; if the parent set it for its
    # own sources, the child (perhaps running other sources) names its own folder, but
    # a folder the user chose is kept.
    code = "import toolkit, numba; print(numba.config.CACHE_DIR); print(toolkit.source_digest())"
    base = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "AUTOSEARCH_NUMBA_CACHE_DIR")}
    base["XDG_CACHE_HOME"] = str(tmp_path)
    inherited = dict(base, NUMBA_CACHE_DIR="/stale", AUTOSEARCH_NUMBA_CACHE_DIR="/stale")
    out = subprocess.run([sys.executable, "-c", code], env=inherited, cwd=REPO, capture_output=True, text=True,
                         check=True)
    cache_dir, digest = out.stdout.split()
    assert cache_dir == str(tmp_path / "autosearch" / "numba" / digest)
    chosen = dict(base, NUMBA_CACHE_DIR=str(tmp_path / "mine"))
    out = subprocess.run([sys.executable, "-c", code], env=chosen, cwd=REPO, capture_output=True, text=True,
                         check=True)
    assert out.stdout.split()[0] == str(tmp_path / "mine")
