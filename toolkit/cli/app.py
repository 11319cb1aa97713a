"""The ``autosearch`` typer app, its consoles, and how commands report errors.

Each command parses options, calls library functions, shows progress on stderr and
results on stdout. An ``AutosearchError`` (bad file, bad option) is printed as one line
and exits with status 1; ``--debug`` shows the traceback instead. Ctrl-C exits 130
after the command has kept what it finished.
"""

from __future__ import annotations

import functools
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
        except KeyboardInterrupt:
            err.print("interrupted: finished work was kept; no output was written for the unfinished step",
                      markup=False, highlight=False)
            raise typer.Exit(130) from None

    return wrapper


def command(group: typer.Typer = app, name: str | None = None):
    """Decorator: register a guarded command of ``group`` (named after the function)."""

    def register(fn):
        group.command(name=name or fn.__name__.replace("_", "-"))(guarded(fn))
        return fn

    return register


def progress() -> Progress:
    """A progress bar on stderr: description, bar, count, time, and a last-item field."""
    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("{task.fields[last]}"),
        console=err,
        transient=False,
    )


def say(text: str) -> None:
    """One result line on stdout, printed literally."""
    out.print(text, markup=False, highlight=False, soft_wrap=True)
