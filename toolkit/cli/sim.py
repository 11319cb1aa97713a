"""Simulator commands: view (draw an episode of any method)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from toolkit.cli.app import command, say
from toolkit.cli.options import (Alpha, Beams, Checkpoint, Force, LidarRange, MaxSteps, Method, Plugins, Protocol,
                                 RandomStart, Seed, Sets, Threads, plugins_and_sets, rollout_overrides)
from toolkit.errors import AutosearchError


@command()
def view(
    bank_file: Annotated[Path, typer.Argument(help="World bank (.h5).")],
    world: Annotated[str, typer.Option(help="Name of the world in the bank.")],
    out_file: Annotated[Path, typer.Option("--out", help=".png (last frame) or .gif (the episode).")],
    method: Annotated[str, typer.Option("--method", "--policy", help=Method.__metadata__[0].help)] = "random",
    alpha: Alpha = None,
    config: Protocol = None,
    steps: Annotated[Optional[int], typer.Option(help="Steps to run (default: a whole episode).")] = None,
    every: Annotated[int, typer.Option(help="GIF: one frame every this many steps.")] = 5,
    seed: Seed = None,
    episode: Annotated[int, typer.Option(help="Episode index of the run to draw (its streams, e.g. its start).")] = 0,
    max_steps: MaxSteps = None,
    random_start: RandomStart = None,
    checkpoint: Checkpoint = None,
    beams: Beams = None,
    lidar_range: LidarRange = None,
    settings: Sets = None,
    plugins: Plugins = None,
    threads: Threads = None,
    force: Force = False,
) -> None:
    """Draw an episode: searched area (magenta), last LiDAR scan (green), path (blue).

    Example: autosearch view data/worlds/subt.h5 --world urban_circuit_practice_03 --steps 400 --out episode.gif
    """
    from toolkit.rollout.config import RolloutConfig, build_config, resolve_settings
    from toolkit.rollout.recording import record_episode
    from toolkit.rundir import check_output
    from toolkit.sim.render import save_recording
    from toolkit.threads import set_threads
    from toolkit.worldgen.bank import WorldBank

    check_output(out_file, force=force, folder=False, inputs=[bank_file, checkpoint], option="--out")
    if out_file.suffix.lower() not in (".png", ".gif"):
        raise AutosearchError(f"--out {str(out_file)!r}: give a .png (last frame) or .gif (animation) file")
    if steps is not None and steps < 1 or every < 1:
        raise AutosearchError("--steps and --every must be at least 1")
    if episode < 0:
        raise AutosearchError("--episode must be non-negative")
    sets = plugins_and_sets(plugins, settings)
    overrides, sim = rollout_overrides(bank_file, [world], None, 1, 1, seed, alpha, None, checkpoint, max_steps,
                                       random_start, beams, lidar_range)
    cfg = build_config(RolloutConfig, method, resolve_settings(method, config, overrides, sim, sets),
                       where=str(config) if config else "settings")
    set_threads(threads)
    w = WorldBank.load(bank_file, names=[world])[0]
    rec = record_episode(w, cfg, episode=episode, steps=steps, every=every)
    t = (len(rec.poses) - 1) * cfg.sim.dt
    found = f", {rec.artifacts_found} of {len(w.artifacts)} artifacts" if w.artifacts else ""
    title = (f"{w.name}, {method}: {rec.searched_m2:,.0f} m² searched{found} in {t:.0f} s"
             + (" (collision)" if rec.terminated else ""))
    save_recording(out_file, rec, title)
    say(f"wrote {out_file}: {title}")
