"""Reading the importer's input files, with errors that say how to fix them."""

from __future__ import annotations

from pathlib import Path

from toolkit.errors import AutosearchError


def read_bytes(path: Path, what: str, fix: str) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise AutosearchError(f"{what} {str(path)!r} not found: {fix}") from None
    except IsADirectoryError:
        raise AutosearchError(f"{what} {str(path)!r} is a folder: {fix}") from None
    except OSError as exc:
        raise AutosearchError(f"cannot read {what} {str(path)!r} ({exc.strerror}): {fix}") from None
