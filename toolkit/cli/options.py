"""Option types shared by several commands, defined once."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from toolkit.methods import method_names

_METHODS = ", ".join(method_names())

Force = Annotated[bool, typer.Option(help="Replace an existing output.")]
Method = Annotated[str, typer.Option(help=f"Method: {_METHODS}, or one that a plugin registers (--plugin).")]
Plugins = Annotated[Optional[list[str]], typer.Option(
    "--plugin", help="Import this module (a name, or a .py file) first, for the methods it registers with "
                     "toolkit.methods.register (repeat for several); installed packages' autosearch.methods entry "
                     "points are found without it.")]
Sets = Annotated[Optional[list[str]], typer.Option(
    "--set", help="Override a setting of the config, KEY=VALUE with a YAML value (dotted keys reach nested "
                  "settings), e.g. --set sim.crop_size=16 --set frontier.clearance=0.1; repeat for several.")]
Beams = Annotated[Optional[int], typer.Option(help="LiDAR beams (default: the config's, 36).")]
LidarRange = Annotated[Optional[float], typer.Option(help="LiDAR range, m (default: the config's, 100).")]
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
                      random_start: bool | None, beams: int | None = None,
                      lidar_range: float | None = None) -> tuple[dict, dict]:
    """(settings, simulator settings) that the options of a rollout command override
    (None: not given); ``--alpha`` and ``--alpha-range`` exclude each other."""
    from toolkit.errors import AutosearchError

    if alpha is not None and alpha_range is not None:
        raise AutosearchError("give --alpha or --alpha-range, not both")
    if world and split is None:
        split = ""  # worlds named on the command line replace a config's split
    settings = {"worlds": str(worlds) if worlds else None, "world_names": world or None, "split": split,
                "episodes": episodes,
                "envs": envs, "seed": seed, "alpha_range": (alpha, alpha) if alpha is not None else alpha_range,
                "checkpoint": str(checkpoint) if checkpoint else None}
    return settings, {"max_steps": max_steps, "random_start": random_start, "lidar_beams": beams,
                      "lidar_range": lidar_range}


def plugins_and_sets(plugins: list[str] | None, sets: list[str] | None) -> dict:
    """Import the ``--plugin`` modules (their methods become known) and read the
    ``--set`` overrides as nested settings."""
    from toolkit.methods import load_plugins
    from toolkit.settings import parse_sets

    load_plugins(plugins)
    return parse_sets(sets)
