"""The ``autosearch`` command line, one module per group of commands."""

# Imported in the order the commands appear in ``autosearch --help``.
from toolkit.cli import worlds  # noqa: F401, I001  (each import registers its commands)
from toolkit.cli import sim, evaluate, dataset, train, plot, reproduce, bench  # noqa: F401
from toolkit.cli.app import app

__all__ = ["app"]
