"""docs/cli.md is the reference that tools/cli_reference.py generates from the typer app."""

from __future__ import annotations

import difflib
import importlib.util
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
REGENERATE = "python tools/cli_reference.py"


def _generator():
    spec = importlib.util.spec_from_file_location("cli_reference", REPO / "tools" / "cli_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_docs_cli_md_is_current():
    text = _generator().render()
    current = (REPO / "docs" / "cli.md").read_text(encoding="utf-8")
    if text != current:
        diff = "".join(list(difflib.unified_diff(current.splitlines(True), text.splitlines(True), "docs/cli.md (committed)",
                                                 "docs/cli.md (generated)", n=1))[:40])
        raise AssertionError(f"docs/cli.md is out of date: run `{REGENERATE}` from the repository root (with .venv's "
                             f"python) and commit docs/cli.md.\n{diff}")


def test_every_command_is_documented():
    import typer.main

    from toolkit.cli import app

    text = _generator().render()
    root = typer.main.get_command(app)
    for name, cmd in root.commands.items():
        assert f"\n## autosearch {name}\n" in text
        for sub in getattr(cmd, "commands", {}):
            assert f"\n## autosearch {name} {sub}\n" in text
    for option in ("--out", "--budget", "--torch-threads", "--warm-start", "--resume", "--guide", "--expert"):
        assert f"`{option}" in text, option


def test_reference_ignores_terminal_width_and_colour(monkeypatch):
    gen = _generator()
    plain = gen.render()
    monkeypatch.setenv("COLUMNS", "37")
    monkeypatch.setenv("FORCE_COLOR", "1")
    monkeypatch.setenv("TERM", "xterm-256color")
    assert gen.render() == plain


def test_methods_registered_elsewhere_stay_out():
    # a method registered before the CLI is imported (a plugin, or a test module) joins
    # the --method help of that process; the reference lists the built-in methods only
    code = ("import sys; sys.path.insert(0, sys.argv[1])\n"
            "from toolkit.methods import Method, register\n"
            "register(Method('plugin-method', 'a third-party method', 'elsewhere:build'))\n"
            "import importlib.util as u\n"
            "s = u.spec_from_file_location('g', sys.argv[1] + '/tools/cli_reference.py'); g = u.module_from_spec(s)\n"
            "s.loader.exec_module(g); sys.stdout.write(g.render())\n")
    out = subprocess.run([sys.executable, "-c", code, str(REPO)], capture_output=True, text=True, check=True,
                         cwd=REPO).stdout
    assert "plugin-method" not in out
    assert out == _generator().render()


def test_check_mode_names_the_command(tmp_path, capsys):
    stale = tmp_path / "cli.md"
    stale.write_text("# old\n", encoding="utf-8")
    gen = _generator()
    assert gen.main(["--check", "--out", str(stale)]) == 1
    assert REGENERATE in capsys.readouterr().err
    assert gen.main(["--out", str(stale)]) == 0
    assert gen.main(["--check", "--out", str(stale)]) == 0
