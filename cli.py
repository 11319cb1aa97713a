"""``autosearch``: the command-line entry point (also ``python cli.py``). The commands
live in ``toolkit/cli/``, one module per group."""

import sys

from toolkit.cli import app


def main() -> None:  # pragma: no cover - entry for `python cli.py`
    app()


if __name__ == "__main__":
    sys.exit(main())
