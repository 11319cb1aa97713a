"""The ``autosearch`` typer app, its consoles, and how commands report errors.

Each command parses options, calls library functions, shows progress on stderr and
results on stdout. An ``AutosearchError`` (bad file, bad option) is printed as one line
and exits with status 1; ``--debug`` shows the traceback instead. Ctrl-C exits 130
after the command has kept what it finished.
"""

from __future__ import annotations

import errno
import functools
import json
import math
import sys

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.text import Text

from toolkit.errors import AutosearchError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Autonomous search by mobile robots: worlds, simulator, frontier baselines, deep RL.",
)
# Not a terminal (pipes, CI logs): wide enough that tables do not wrap.
out = Console(width=None if sys.stdout.isatty() else 160)
err = Console(stderr=True)
_state = {"debug": False}


@app.callback()
def _main(debug: bool = typer.Option(False, help="Show full tracebacks on errors.")) -> None:
    _state["debug"] = debug


def error_line(message: str) -> Text:
    """``error: message`` with the message printed literally (no markup)."""
    return Text.assemble(("error: ", "bold red"), message)


_DISK_ERRORS = {
    errno.ENOSPC: "the disk is full",
    errno.EDQUOT: "the disk quota is used up",
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.EIO: "input/output error (a failing disk?)",
    errno.EFBIG: "the file is too large for the file system",
}


def disk_error(exc: OSError) -> str | None:
    """One line for an ``OSError`` that the machine's disks caused (None: another)."""
    what = _DISK_ERRORS.get(exc.errno)
    if what is None:
        return None
    where = f" at {str(exc.filename)!r}" if exc.filename else ""
    return f"{what}{where} ({exc.strerror}): nothing half-written was left; free some space or choose another output"


def guarded(fn):
    """Wrap a command so that project errors print one line and exit 1."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except AutosearchError as exc:
            if _state["debug"]:
                raise
            err.print(error_line(str(exc)), highlight=False, soft_wrap=True)
            raise typer.Exit(1) from None
        except OSError as exc:
            # the machine's disks (full, read-only, not ours), not the toolkit: one line
            message = disk_error(exc)
            if _state["debug"] or message is None:
                raise
            err.print(error_line(message), highlight=False, soft_wrap=True)
            raise typer.Exit(1) from None
        except KeyboardInterrupt as exc:
            # a command that knows better says what it kept in a note on the exception
            notes = getattr(exc, "__notes__", None)
            text = notes[-1] if notes else "finished work was kept; no output was written for the unfinished step"
            err.print(Text(f"interrupted: {text}"), highlight=False, soft_wrap=True)
            raise typer.Exit(130) from None

    return wrapper


def command(group: typer.Typer = app, name: str | None = None):
    """Decorator: register a guarded command of ``group`` (named after the function)."""

    def register(fn):
        group.command(name=name or fn.__name__.replace("_", "-"))(guarded(fn))
        return fn

    return register


class VanishingProgress(Progress):
    """A progress bar that vanishes when its block fails, so that the error is the one
    line the command prints."""

    def __exit__(self, exc_type, exc_val, exc_tb) -> None:
        if exc_type is not None:
            self.live.transient = True
        super().__exit__(exc_type, exc_val, exc_tb)


def progress() -> Progress:
    """A progress bar on stderr: description, bar, count, time, and a last-item field
    (world names and other user text, printed literally). It vanishes on an error."""
    return VanishingProgress(
        TextColumn("{task.description}", markup=False),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("{task.fields[last]}", markup=False),
        console=err,
        transient=False,
    )


def say(text: str) -> None:
    """One result line on stdout, printed literally."""
    out.print(text, markup=False, highlight=False, soft_wrap=True)


def literal(value: object) -> Text:
    """``value`` as text that rich prints as it is (table cells and titles holding
    world names, paths or other user text: ``[b]`` stays ``[b]``)."""
    return Text(str(value))


def _finite(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def print_json(value: object) -> None:
    """``value`` as strict JSON on stdout: NaN and infinities become null (a bare NaN
    is not JSON, and most parsers refuse it)."""
    out.print_json(json.dumps(_finite(value), allow_nan=False, default=str))
