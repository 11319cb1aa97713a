"""Option types shared by several commands, defined once."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from toolkit.methods import method_names

_METHODS = ", ".join(method_names())

Force = Annotated[bool, typer.Option(help="Replace an existing output.")]
Method = Annotated[str, typer.Option(help=f"Method: {_METHODS}.")]
Alpha = Annotated[Optional[float], typer.Option(help="Fixed alpha in [0, 1] (frontier methods).")]
AlphaRange = Annotated[Optional[tuple[float, float]],
                       typer.Option(help="Draw alpha per episode uniformly from LO HI (frontier methods).")]
Protocol = Annotated[Optional[Path], typer.Option("--config", help="Protocol file, e.g. data/configs/paper.yaml.")]
Worlds = Annotated[Optional[Path], typer.Option(help="World bank (default data/worlds/subt.h5).")]
WorldNames = Annotated[Optional[list[str]], typer.Option("--world", help="World name (repeat for several; default all).")]
Split = Annotated[Optional[str], typer.Option(help="Only the bank's worlds of this split (train or test).")]
Envs = Annotated[Optional[int], typer.Option(help="Environments stepped together (does not change the episodes).")]
Seed = Annotated[Optional[int], typer.Option(help="Seed of the run's random streams.")]
Threads = Annotated[Optional[int], typer.Option(help="numba threads (default: numba's).")]
TorchThreads = Annotated[Optional[int], typer.Option(help="torch threads (default: torch's).")]
RandomStart = Annotated[Optional[bool], typer.Option(
    "--random-start/--fixed-start",
    help="Start each episode at its own random reachable pose (the same starts for every method), or at the "
         "world's start (default: the config's).")]
Checkpoint = Annotated[Optional[Path], typer.Option(help="Trained policy checkpoint (method ppo).")]
MaxSteps = Annotated[Optional[int], typer.Option(help="Steps per episode (default the config's, 1000).")]
Json = Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")]


def rollout_overrides(worlds: Path | None, world: list[str] | None, split: str | None, episodes: int | None,
                      envs: int | None,
                      seed: int | None, alpha: float | None, alpha_range: tuple[float, float] | None,
                      checkpoint: Path | None, max_steps: int | None,
                      random_start: bool | None) -> tuple[dict, dict]:
    """(settings, simulator settings) that the options of a rollout command override
    (None: not given); ``--alpha`` and ``--alpha-range`` exclude each other."""
    from toolkit.errors import AutosearchError

    if alpha is not None and alpha_range is not None:
        raise AutosearchError("give --alpha or --alpha-range, not both")
    settings = {"worlds": str(worlds) if worlds else None, "world_names": world or None, "split": split,
                "episodes": episodes,
                "envs": envs, "seed": seed, "alpha_range": (alpha, alpha) if alpha is not None else alpha_range,
                "checkpoint": str(checkpoint) if checkpoint else None}
    return settings, {"max_steps": max_steps, "random_start": random_start}
