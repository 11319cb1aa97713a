"""Output folders and files of every command, and reading run folders back.

Every refusal is checked by :func:`check_output` before any work starts: the nearest
existing folder above the output is not a writable folder (missing folders below it
are created, as ``mkdir -p`` does, once every check has passed), the output is one of the command's inputs (or holds
or lies inside one), it exists without ``force`` (or ``append``), it is a file where a
folder is expected or the reverse, or ``force`` would replace something that is not the
kind of output the command writes.

Files are written by :func:`atomic_path` (a temporary file beside the target, fsynced,
then one rename), so an interrupted command leaves either no file or the old one; an
output of several files (a figure's PNG, PDF and sidecar, a report and its figures) by
:func:`atomic_files`, all of them or none.
An output folder has one writer for the command's life: :func:`owned` holds a lock on
it and refuses a second command at once, naming the holder. Folders are built under a
temporary name beside the target and swapped in by :func:`replace_dir` only when
complete (:func:`output_dir`) or, for a long run written as it goes, only once the new
output has something to keep (:func:`building`): the old output is renamed to
``.NAME.old``, the new one into place, the old one removed. An interrupted swap is
repaired by the next ``check_output`` on that path (the old folder restored if the new
one never arrived, else deleted), so nothing a user had is lost.

A *run folder* (``autosearch eval``, ``autosearch train``) holds ``manifest.json``
(format ``autosearch.run``: kind, resolved config, command, provenance),
``episodes.csv`` (one row per episode) and, for evaluations, ``curves.h5``
(``searched_m2`` and ``artifacts_found``, float32 (episodes, max_steps + 1), NaN after
an episode's end; runs before artifacts have only ``searched_m2``);
:func:`read_run` reads one back.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.errors import AutosearchError

RUN_FORMAT = "autosearch.run"
RUN_VERSION = 1
CURVES_FORMAT = "autosearch.curves"
CURVES_VERSION = 1
MANIFEST = "manifest.json"
EPISODES = "episodes.csv"
CURVES = "curves.h5"


def _old(path: Path) -> Path:
    return path.with_name(f".{path.name}.old")


def _remove(path: Path) -> None:
    """Delete a file, link or folder tree at ``path`` (nothing if absent)."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


def recover_swap(path: str | os.PathLike) -> None:
    """Repair an interrupted :func:`replace_dir` at ``path``: restore the old output
    if the new one never arrived, else delete the stale old copy. Refuses (before any
    work) when the stale copy cannot be removed or is not a folder."""
    path = Path(path)
    old = _old(path)
    if not (old.exists() or old.is_symlink()):
        return
    if old.is_symlink() or not old.is_dir():
        raise AutosearchError(f"{str(old)!r} is in the way of replacing {str(path)!r} (autosearch keeps the old "
                              "output there while it swaps in the new one): move or remove it")
    try:
        if path.exists():
            shutil.rmtree(old)
        else:
            os.replace(old, path)
    except OSError as exc:
        raise AutosearchError(f"cannot clear the stale {str(old)!r} left by an interrupted command "
                              f"({exc.strerror}): remove it by hand") from None


@contextlib.contextmanager
def locked(path: str | os.PathLike, timeout_s: float = 120.0) -> Iterator[None]:
    """Hold an exclusive advisory lock for changing the file ``path``, so that two
    commands that read, change and rewrite one file (``import-world --append``) take
    turns instead of one losing the other's change. The lock is ``fcntl.flock`` on the
    folder holding ``path`` (no lock file is left behind; the file itself cannot carry
    the lock, since it is replaced by a rename). Waits up to ``timeout_s`` for another
    holder, then refuses."""
    import fcntl
    import time

    path = Path(path)
    folder = path.parent
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError as exc:
        raise AutosearchError(f"cannot open the folder {str(folder)!r} to lock {path.name!r} ({exc.strerror})") from None
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise AutosearchError(f"another command has been writing into {str(folder)!r} for over "
                                          f"{timeout_s:g} s: wait for it to finish, then retry") from None
                time.sleep(0.05)
        yield
    finally:
        os.close(fd)  # releases the lock


def _lock_file(path: Path) -> Path:
    return path.with_name(f".{path.name}.lock")


def _holder(fd: int) -> str:
    """Who holds the lock file open at ``fd`` (what it wrote there), in words."""
    try:
        who = json.loads(os.pread(fd, 4096, 0).decode())
        return f"pid {int(who['pid'])}: {who['command']}"
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return "another command"  # it has not written its name yet


@contextlib.contextmanager
def owned(path: str | os.PathLike, what: str = "run folder", option: str = "--out") -> Iterator[Path]:
    """Hold the output ``path`` (a run folder, dataset or study) for the command's
    life, so that it has one writer: a second command that asks for it is refused at
    once, in one line naming the holder's pid and command.

    The lock is ``fcntl.flock`` on ``.NAME.lock`` beside the output (the output itself
    may not exist yet, and ``--force`` swaps it for a new folder). The kernel releases
    it when its holder ends, however it ends (a SIGKILL included), so a lock is never
    stale; the file is removed on a normal exit, and one left by a killed command is
    taken over by the next. Call :func:`check_output` first (it creates the parent
    folder); the command then checks its output again under the lock, since another
    writer may have made it meanwhile.
    """
    import fcntl
    import sys

    path = Path(path)
    lock = _lock_file(path)
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise AutosearchError(f"cannot create the lock {str(lock)!r} for {what} {str(path)!r} "
                                  f"({exc.strerror}): choose another {option}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise AutosearchError(f"{what} {str(path)!r} is being written by another command ({holder}): wait for "
                                  f"it to end, or choose another {option}") from None
        try:  # a holder that ended may have removed the file between our open and flock
            same = os.path.samestat(os.stat(lock), os.fstat(fd))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        command = " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else "python"
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps({"pid": os.getpid(), "command": command}).encode(), 0)
        yield path
    finally:
        with contextlib.suppress(FileNotFoundError):
            lock.unlink()  # before the lock goes: a waiting opener sees the file gone and retries
        os.close(fd)


class Build:
    """An output folder being built over a long run (see :func:`building`).

    Attributes:
        path: the output.
        folder: where to write now: ``path``, or a new folder beside it.
        replacing: an output was there (``folder`` is then the new one beside it).
    """

    def __init__(self, path: Path, folder: Path, replacing: bool):
        self.path, self.folder, self.replacing = path, folder, replacing
        self.kept = False

    def keep(self) -> None:
        """The new output has something to keep: it stays (or, replacing, is swapped in)."""
        self.kept = True


@contextlib.contextmanager
def building(path: str | os.PathLike, in_place: bool = False) -> Iterator[Build]:
    """Build the output folder ``path`` over a long run (training), written as it goes.

    With nothing at ``path`` (or an empty folder), the run writes into ``path`` itself,
    so that a killed run leaves what it wrote, to be continued. With an output there
    (``--force``), it writes into a new folder beside it, and the old output stays
    until the new one is swapped in. Either way the block calls ``keep()`` once the new
    output has something to keep; when the block ends without (an error or an
    interrupt came first), what the block wrote is removed and ``path`` is as it was.
    ``in_place``: continue the output at ``path`` (``--resume``), kept whatever happens.
    Hold :func:`owned` and call :func:`check_output` first.
    """
    path = Path(path)
    if in_place:
        build = Build(path, path, replacing=False)
        build.keep()
        yield build
        return
    replacing = path.is_dir() and any(path.iterdir())
    created = not path.exists()
    if replacing:
        folder = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".new", dir=path.parent))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(folder, 0o777 & ~umask)  # mkdtemp makes it private
    else:
        folder = path
        folder.mkdir(exist_ok=True)
    build = Build(path, folder, replacing)
    try:
        yield build
    finally:
        if build.kept and replacing:
            replace_dir(folder, path)
        elif not build.kept:
            if replacing or created:
                shutil.rmtree(folder, ignore_errors=True)
            else:  # the user's empty folder: empty again
                for item in folder.iterdir():
                    _remove(item)


def _inside(a: Path, b: Path) -> bool:
    """True when ``a`` is ``b`` or lies inside folder ``b`` (both resolved)."""
    return a == b or b in a.parents


def check_output(
    path: str | os.PathLike,
    *,
    force: bool = False,
    folder: bool = True,
    inputs: Sequence[str | os.PathLike | None] = (),
    append: bool = False,
    replaceable: Callable[[Path], bool] | None = None,
    what: str = "output",
    option: str = "--out",
    hint: str = "",
) -> Path:
    """Check that ``path`` may be written and create its missing parent folders (it
    changes nothing else but repairing an interrupted swap); return it as a Path.

    Args:
        force: an existing output may be replaced.
        folder: the output is a folder (else a file).
        inputs: files and folders the command reads: the output may not be one, hold
            one or lie inside one.
        append: the command adds to an existing file (so it may exist without force).
        replaceable: with ``force``, only an output for which this returns True (or an
            empty folder) may be replaced: never delete what the command did not write.
        what: how messages name the output (e.g. "run folder", "dataset folder").
        option: the command-line option that names it.
        hint: added to the "already exists" refusal (e.g. another option to use).
    """
    path = Path(path)
    parent = path.parent
    _writable_ancestor(parent, option, path)
    if folder and parent.is_dir():
        recover_swap(path)
    target = path.resolve()
    for item in inputs:
        if item is None:
            continue
        src = Path(item).resolve()
        if target == src:
            raise AutosearchError(f"{option} {str(path)!r} is the input {str(item)!r}: writing it would destroy "
                                  f"the input, choose another {option}")
        if _inside(target, src):
            raise AutosearchError(f"{option} {str(path)!r} lies inside the input {str(item)!r}: choose an "
                                  f"{option} outside it")
        if _inside(src, target):
            raise AutosearchError(f"{option} {str(path)!r} holds the input {str(item)!r}: replacing it would "
                                  f"destroy the input, choose another {option}")
    if not path.exists():
        parent.mkdir(parents=True, exist_ok=True)  # as mkdir -p: every refusal has passed
        return path
    if folder and not path.is_dir():
        raise AutosearchError(f"{str(path)!r} is a file, not a {what}: choose another {option}")
    if not folder and path.is_dir():
        raise AutosearchError(f"{str(path)!r} is a folder: give {option} a file name")
    if append:
        return path
    empty = folder and not any(path.iterdir())
    if empty:
        return path
    if not force:
        raise AutosearchError(f"{what} {str(path)!r} already exists: choose another {option} or pass --force "
                              f"to replace it{hint}")
    if replaceable is not None and not replaceable(path):
        raise AutosearchError(f"{str(path)!r} is not a {what}: refusing to replace it, choose another {option}")
    if not os.access(path, os.W_OK):
        raise AutosearchError(f"{str(path)!r} is read-only: cannot replace it, choose another {option}")
    return path


def check_creatable(folder: str | os.PathLike, option: str) -> Path:
    """A folder the command creates if needed (``--preview``): it is a folder if it
    exists, and its nearest existing ancestor is a writable folder."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise AutosearchError(f"{option} {str(folder)!r} is a file, not a folder: choose another {option}")
    _writable_ancestor(folder, option, folder)
    return folder


def _writable_ancestor(folder: Path, option: str, shown: Path) -> Path:
    """The nearest existing folder at or above ``folder``, refused unless it is a
    writable folder (the missing ones below it can then be created)."""
    base = folder
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise AutosearchError(f"{option} {str(shown)!r}: {str(base)!r} is a file, not a folder: choose another {option}")
    if not os.access(base, os.W_OK | os.X_OK):
        raise AutosearchError(f"cannot write into {str(base)!r} (read-only or not yours): choose another {option}")
    return base


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto ``path`` on success.

    On any exception the temporary file is removed and ``path`` is left as it was
    (:func:`atomic_files` of one file).
    """
    with atomic_files([path]) as tmp:
        yield tmp[Path(path)]


@contextlib.contextmanager
def atomic_files(paths: Sequence[str | os.PathLike]) -> Iterator[dict[Path, Path]]:
    """Write the files ``paths`` (an output of several files: a figure's PNG, PDF and
    sidecar; a report and its figures) together or not at all.

    Yields {target: a temporary file beside it} for the block to write. When the block
    ends without error, the temporaries are fsynced and swapped in; on any error they
    are removed and every target is left as it was. With several files, each target's
    old file is kept aside (a hard link, else a copy) until all are in place, and put
    back if a rename fails: a failure never leaves a mix of new and old files, and
    never deletes what the user had.
    """
    targets = [check_output(p, folder=False, force=True) for p in paths]
    if len({t.resolve() for t in targets}) != len(targets):
        raise ValueError(f"atomic_files: a path is given twice in {[str(t) for t in targets]}")
    tmps: dict[Path, Path] = {}
    try:
        for t in targets:
            tmps[t] = _temporary(t)
        yield dict(tmps)
        for tmp in tmps.values():
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
        _swap_in(tmps)
    except BaseException as exc:
        for tmp in tmps.values():
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        by_tmp = {str(tmp): t for t, tmp in tmps.items()}
        _name_the_output(exc, by_tmp.get(str(getattr(exc, "filename", None)), targets[0] if targets else Path()))
        raise


def _temporary(path: Path, suffix: str = ".tmp") -> Path:
    """A new empty file beside ``path``, hidden, with the mode a plain open() gives."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    # mkstemp makes the file private (0600); give it the mode a plain open() would.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    return Path(tmp)


def _swap_in(tmps: dict[Path, Path]) -> None:
    """Rename every temporary onto its target; with several, all or none."""
    if len(tmps) == 1:
        ((target, tmp),) = tmps.items()
        os.replace(tmp, target)
        return
    kept: dict[Path, Path] = {}
    swapped: list[Path] = []
    try:
        for target in tmps:
            if target.exists():
                kept[target] = _keep(target)
        for target, tmp in tmps.items():
            os.replace(tmp, target)
            swapped.append(target)
    except BaseException:
        for target in swapped:  # put back what was there (or nothing, where nothing was)
            if target in kept:
                os.replace(kept.pop(target), target)
            else:
                target.unlink()
        for old in kept.values():
            old.unlink()
        raise
    for old in kept.values():
        with contextlib.suppress(FileNotFoundError):
            old.unlink()


def _keep(path: Path) -> Path:
    """The old file at ``path`` kept aside, beside it: a hard link (the file stays in
    place), else a copy."""
    old = _temporary(path, ".old")
    old.unlink()
    try:
        os.link(path, old)
    except OSError:
        shutil.copy2(path, old)
    return old


def replace_dir(tmp: Path, path: Path) -> None:
    """Move the complete folder ``tmp`` to ``path``, replacing what is there."""
    if path.exists():
        old = _old(path)
        _remove(old)
        os.replace(path, old)
        os.replace(tmp, path)
        shutil.rmtree(old, ignore_errors=True)  # recover_swap finishes what is left
    else:
        os.replace(tmp, path)


@contextlib.contextmanager
def output_dir(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a new empty folder beside ``path``; when the block ends without error it
    replaces ``path``, otherwise it is removed and ``path`` left as it was. Call
    :func:`check_output` first."""
    path = Path(path)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it private
        replace_dir(tmp, path)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        _name_the_output(exc, path)
        raise


def _name_the_output(exc: BaseException, path: Path) -> None:
    """A failed write (a full disk raises from ``write`` with no file name) names the
    output it was for, not the temporary file that is gone."""
    if isinstance(exc, OSError) and (exc.filename is None or ".tmp" in str(exc.filename)):
        exc.filename = str(path)


# --- run folders ----------------------------------------------------------------------
def is_run(path: Path) -> bool:
    """True for a folder with a run manifest (what ``--force`` may replace)."""
    try:
        return json.loads((path / MANIFEST).read_text()).get("format") == RUN_FORMAT
    except (OSError, ValueError, AttributeError):
        return False


def write_manifest(folder: Path, manifest: dict[str, Any]) -> None:
    """``manifest.json`` with the run format stamped in (atomic)."""
    data = {"format": RUN_FORMAT, "format_version": RUN_VERSION, **manifest}
    with atomic_path(folder / MANIFEST) as tmp:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=True, allow_nan=False, default=_json_default))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")


def write_episodes(path: Path, columns: Sequence[str], rows: Sequence[dict[str, Any]], append: bool = False) -> None:
    """Rows of an ``episodes.csv`` (header written unless appending)."""
    with open(path, "a" if append else "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(columns))
        if not append:
            writer.writeheader()
        writer.writerows(rows)


def truncate_episodes(path: Path, keep: int) -> None:
    """Keep the header and the first ``keep`` rows of an ``episodes.csv`` (atomic):
    those its run's counters say were finished, dropping any written after them (a
    part-written last row included)."""
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    if len(lines) <= keep + 1 and (not lines or lines[-1].endswith("\n")):
        return
    with atomic_path(path) as tmp:
        tmp.write_text("".join(lines[: keep + 1]))


@dataclasses.dataclass
class Run:
    """A run folder read back.

    Attributes:
        path: the folder.
        manifest: manifest.json (``kind``, ``config``, ``command``, provenance, ...).
        columns: episodes.csv as one numpy array per column (int, float, bool or str).
        curves: curves.h5 arrays by name (empty for runs without curves).
        dt: seconds per curve step (None without curves).
    """

    path: Path
    manifest: dict[str, Any]
    columns: dict[str, np.ndarray]
    curves: dict[str, np.ndarray]
    dt: float | None

    @property
    def kind(self) -> str:
        return str(self.manifest.get("kind", ""))

    @property
    def method(self) -> str:
        return str(self.manifest.get("config", {}).get("method", ""))

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def rows(self) -> list[dict[str, Any]]:
        """episodes.csv as a list of dicts of Python values."""
        return [{k: v[i].item() for k, v in self.columns.items()} for i in range(len(self))]


def _column(values: list[str]) -> np.ndarray:
    """The narrowest of int, float, bool and str that holds every value."""
    for cast in (int, float):
        try:
            return np.array([cast(v) for v in values])
        except ValueError:
            pass
    if set(values) <= {"True", "False"}:
        return np.array([v == "True" for v in values], bool)
    return np.array(values, dtype=str)


def read_run(path: str | os.PathLike) -> Run:
    """Read a run folder (``autosearch eval`` or ``train`` output), refusing with one
    line what is not one or is damaged."""
    path = Path(path)
    if not path.exists():
        raise AutosearchError(f"run folder {str(path)!r} not found: check the path")
    if not path.is_dir():
        raise AutosearchError(f"{str(path)!r} is a file, not a run folder (give the folder 'autosearch eval' or "
                              "'autosearch train' wrote)")
    try:
        manifest = json.loads((path / MANIFEST).read_text())
    except FileNotFoundError:
        raise AutosearchError(f"{str(path)!r} is not a run folder: it has no {MANIFEST} (give a folder written by "
                              "'autosearch eval' or 'autosearch train')") from None
    except (OSError, UnicodeDecodeError, ValueError):
        raise AutosearchError(f"{str(path / MANIFEST)!r} is not valid JSON (truncated or edited): rerun the "
                              "command that wrote it") from None
    if not isinstance(manifest, dict) or manifest.get("format") != RUN_FORMAT:
        raise AutosearchError(f"{str(path)!r} is not an autosearch run folder (its manifest has format "
                              f"{manifest.get('format') if isinstance(manifest, dict) else None!r}, not {RUN_FORMAT!r})")
    if manifest.get("format_version") != RUN_VERSION:
        raise AutosearchError(f"{str(path)!r} is run format version {manifest.get('format_version')!r}; this toolkit "
                              f"reads version {RUN_VERSION}: rerun it with this version")
    try:
        with open(path / EPISODES, newline="") as fh:
            table = list(csv.reader(fh))
    except FileNotFoundError:
        raise AutosearchError(f"run folder {str(path)!r} has no {EPISODES}: the run did not finish any "
                              "episode, or the file was removed") from None
    except (OSError, UnicodeDecodeError, csv.Error):
        raise AutosearchError(f"{str(path / EPISODES)!r} is not a readable CSV file: rerun the command") from None
    if not table:
        raise AutosearchError(f"{str(path / EPISODES)!r} is empty (no header): rerun the command")
    header, body = table[0], table[1:]
    if any(len(r) != len(header) for r in body):
        bad = next(i for i, r in enumerate(body) if len(r) != len(header))
        raise AutosearchError(f"{str(path / EPISODES)!r}: row {bad + 1} has {len(body[bad])} values for "
                              f"{len(header)} columns (truncated or edited)")
    columns = {name: _column([r[k] for r in body]) if body else np.array([]) for k, name in enumerate(header)}
    curves, dt = {}, None
    if (path / CURVES).exists():
        curves, dt = _read_curves(path / CURVES, len(body))
    return Run(path, manifest, columns, curves, dt)


def _read_curves(path: Path, rows: int) -> tuple[dict[str, np.ndarray], float]:
    import h5py

    try:
        with h5py.File(path, "r") as fh:
            if fh.attrs.get("format") != CURVES_FORMAT:
                raise AutosearchError(f"{str(path)!r} is not an autosearch curves file")
            dt = float(fh.attrs["dt"])
            arrays = {name: fh[name][()] for name in fh}
    except (OSError, KeyError):
        raise AutosearchError(f"{str(path)!r} is not a readable curves file (truncated or damaged): rerun the "
                              "evaluation") from None
    for name, arr in arrays.items():
        if arr.ndim != 2 or arr.shape[0] != rows:
            raise AutosearchError(f"{str(path)!r}: {name} has shape {arr.shape}, expected {rows} rows (one per "
                                  "episode): the run folder is inconsistent, rerun it")
    if not (math.isfinite(dt) and dt > 0):
        raise AutosearchError(f"{str(path)!r}: dt {dt} is not a positive number")
    return arrays, dt
