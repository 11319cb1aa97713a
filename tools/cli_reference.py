"""Write ``docs/cli.md``, the command-line reference, from the ``autosearch`` typer app.

    python tools/cli_reference.py            # rewrite docs/cli.md
    python tools/cli_reference.py --check    # exit 1 if docs/cli.md is not current

The reference is built from the app's click command tree (``typer.main.get_command``):
every command and sub-command with its usage line, help text and a table of its
arguments and options (type, default, help). It reads only plain attributes of the
commands and parameters (``name``, ``opts``, ``secondary_opts``, ``default``,
``required``, ``help``, ``nargs``, ``multiple``, ``hidden``), never a help formatter, so
the file does not depend on the terminal's width or colours. Paths in defaults are
written relative to the repository, and the list of methods in help texts is the
toolkit's built-in one (``BUILTIN_METHODS``), whatever else was registered in the
process (tests and users add their own with ``toolkit.methods.register``).

Other branches add options in parallel: after a merge, rerun the first command above
and commit ``docs/cli.md``; ``tests/test_cli_reference.py`` fails until then.
"""

from __future__ import annotations

import argparse
import enum
import inspect
import os
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:  # run as a script from anywhere
    sys.path.insert(0, str(REPO))

OUT = REPO / "docs" / "cli.md"
COMMAND = "python tools/cli_reference.py"
PROG = "autosearch"
#: Characters that would change the meaning of text in a Markdown table cell.
_MD_SPECIAL = "\\`*_[]<>|#"


def builtin_methods() -> list[str]:
    """Names of the methods the toolkit registers itself (builders inside ``toolkit``)."""
    from toolkit.methods import get_method, method_names

    return [m for m in method_names() if get_method(m).builder.startswith("toolkit.")]


def _methods_text() -> tuple[str, str]:
    """(the method list the CLI's help texts were built with, the built-in list)."""
    from toolkit.cli import options

    return options._METHODS, ", ".join(builtin_methods())


def _md(text: str) -> str:
    """``text`` on one line, Markdown specials escaped (for table cells)."""
    text = " ".join(text.split())
    return "".join("\\" + ch if ch in _MD_SPECIAL else ch for ch in text)


def _help_text(text: str | None) -> str:
    """A command's help as click shows it: up to a form feed, ``\\b`` markers dropped."""
    if not text:
        return ""
    text = text.split("\f", 1)[0]
    lines = [ln for ln in text.expandtabs().splitlines() if ln.strip() != "\b"]
    return inspect.cleandoc("\n".join(lines)).strip()


def _path_text(value: os.PathLike) -> str:
    p = Path(value)
    if p.is_absolute():
        try:
            return Path(os.path.relpath(p, REPO)).as_posix()
        except ValueError:  # another drive (Windows)
            return p.as_posix()
    return p.as_posix()


def _value_text(value: Any) -> str:
    if isinstance(value, enum.Enum):
        return _value_text(value.value)
    if isinstance(value, os.PathLike):
        return _path_text(value)
    if isinstance(value, (list, tuple)):
        return " ".join(_value_text(v) for v in value)
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _is_option(param) -> bool:
    return getattr(param, "param_type_name", "") == "option"


def _is_flag(param) -> bool:
    return bool(getattr(param, "is_flag", False)) or bool(param.secondary_opts)


def _type_name(param, ctx) -> str:
    """The parameter's type as its help names it (``path``, ``int``, ``float,float``, ...)."""
    if _is_option(param) and _is_flag(param):
        return "flag"
    name = getattr(getattr(param, "type", None), "name", None)  # click's ParamType (typer on click)
    if name:
        return str(name)
    shown = getattr(param, "display_type", None)  # typer's own parameters (typer with click inside)
    if callable(shown):
        shown = shown(ctx)
    return shown.strip("<>") if isinstance(shown, str) else ""


def _default_text(param) -> str:
    if param.required:
        return "required"
    default = param.default
    if default is None or callable(default) or default is Ellipsis or type(default).__name__.endswith("Sentinel"):
        return ""
    if _is_option(param) and _is_flag(param) and isinstance(default, bool):
        if param.secondary_opts:
            return param.opts[0] if default else param.secondary_opts[0]
        return "on" if default else "off"
    if isinstance(default, (list, tuple)) and not default:
        return ""
    return _value_text(default)


def _names(param) -> str:
    if not _is_option(param):
        return param.name.upper()
    return " / ".join([", ".join(param.opts)] + ([", ".join(param.secondary_opts)] if param.secondary_opts else []))


def _usage(path: str, cmd) -> str:
    params = [p for p in cmd.params if not getattr(p, "hidden", False)]
    pieces = [path]
    if any(_is_option(p) for p in params) or getattr(cmd, "add_help_option", True):
        pieces.append("[OPTIONS]")
    for p in params:
        if _is_option(p):
            continue
        name = p.name.upper() + ("..." if p.nargs == -1 or getattr(p, "multiple", False) else "")
        pieces.append(name if p.required else f"[{name}]")
    if hasattr(cmd, "commands"):
        pieces.append("COMMAND [ARGS]...")
    return " ".join(pieces)


def _subcommands(cmd, ctx) -> list[tuple[str, Any]]:
    names = cmd.list_commands(ctx) if hasattr(cmd, "list_commands") else list(cmd.commands)
    subs = [(n, cmd.commands[n]) for n in names]
    return [(n, c) for n, c in subs if not getattr(c, "hidden", False)]


def _first_line(text: str) -> str:
    return text.split("\n\n", 1)[0].replace("\n", " ").strip()


def _walk(cmd, path: str, ctx, out: list[tuple[str, Any, Any]]) -> None:
    out.append((path, cmd, ctx))
    for name, sub in _subcommands(cmd, ctx) if hasattr(cmd, "commands") else ():
        _walk(sub, f"{path} {name}", type(ctx)(sub, info_name=name, parent=ctx), out)


def _anchor(path: str) -> str:
    return path.replace(" ", "-").lower()


def render(app=None) -> str:
    """The Markdown text of the reference of ``app`` (default: the ``autosearch`` app)."""
    import typer.main

    if app is None:
        from toolkit.cli import app
    root = typer.main.get_command(app)
    commands: list[tuple[str, Any, Any]] = []
    ctx = root.context_class(root, info_name=PROG)
    _walk(root, PROG, ctx, commands)
    registered, builtin = _methods_text()

    def fix(text: str) -> str:
        return text.replace(registered, builtin) if registered and registered != builtin else text

    lines = ["# Command-line reference", "",
             f"<!-- Generated by `{COMMAND}` from the typer app; do not edit by hand. -->", "",
             f"Every `{PROG}` command (also `python cli.py`), generated from the command tree of",
             "`toolkit/cli/`. After adding or changing an option, regenerate this page with",
             "", "```", COMMAND, "```", "",
             "`tests/test_cli_reference.py` fails while it is out of date. Every command also takes",
             "`--help`, which prints the same text in the terminal.", "",
             "| command | what it does |", "|---|---|"]
    for path, cmd, _ in commands[1:]:
        lines.append(f"| [`{path}`](#{_anchor(path)}) | {_md(fix(_first_line(_help_text(cmd.help))))} |")
    lines.append("")
    for path, cmd, ctx in commands:
        lines += [f"## {path}", "", "```", _usage(path, cmd), "```", ""]
        text = fix(_help_text(cmd.help))
        if text:
            lines += ["```text", text, "```", ""]
        params = [p for p in cmd.params if not getattr(p, "hidden", False)]
        if params:
            lines += ["| argument / option | type | default | help |", "|---|---|---|---|"]
            for p in params:
                cells = (f"`{_names(p)}`", _md(_type_name(p, ctx)), _md(_default_text(p)), _md(fix(p.help or "")))
                lines.append("| " + " | ".join(cells) + " |")
            lines.append("")
        if hasattr(cmd, "commands") and cmd is not root:
            subs = _subcommands(cmd, ctx)
            lines += ["| sub-command | what it does |", "|---|---|"]
            for name, sub in subs:
                sub_path = f"{path} {name}"
                lines.append(f"| [`{sub_path}`](#{_anchor(sub_path)}) | {_md(fix(_first_line(_help_text(sub.help))))} |")
            lines.append("")
    return "\n".join(lines).rstrip("\n") + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Write docs/cli.md from the autosearch typer app.")
    parser.add_argument("--check", action="store_true", help="exit 1 if docs/cli.md is not current; write nothing")
    parser.add_argument("--out", type=Path, default=OUT, help="file to write (default docs/cli.md)")
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        current = args.out.read_text(encoding="utf-8") if args.out.exists() else ""
        if current != text:
            print(f"{_path_text(args.out)} is out of date: run {COMMAND}", file=sys.stderr)
            return 1
        print(f"{_path_text(args.out)} is current")
        return 0
    tmp = args.out.with_name(f".{args.out.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, args.out)
    print(f"wrote {_path_text(args.out)} ({text.count(chr(10))} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
