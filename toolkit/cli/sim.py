"""Simulator commands: view (draw an episode of any method)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from toolkit.cli.app import command, say
from toolkit.cli.options import Checkpoint, Force, Method, RandomStart
from toolkit.errors import AutosearchError


@command()
def view(
    bank_file: Annotated[Path, typer.Argument(help="World bank (.h5).")],
    world: Annotated[str, typer.Option(help="Name of the world in the bank.")],
    out_file: Annotated[Path, typer.Option("--out", help=".png (last frame) or .gif (the episode).")],
    policy: Method = "random",
    alpha: Annotated[float, typer.Option(help="Frontier planners' alpha (cost weight) in [0, 1].")] = 0.5,
    steps: Annotated[Optional[int], typer.Option(help="Steps to run (default: a whole episode).")] = None,
    every: Annotated[int, typer.Option(help="GIF: one frame every this many steps.")] = 5,
    beams: Annotated[int, typer.Option(help="LiDAR beams.")] = 36,
    seed: Annotated[int, typer.Option(help="Seed of the run (episode streams).")] = 0,
    episode: Annotated[int, typer.Option(help="Episode index of the run to draw (its streams, e.g. its start).")] = 0,
    random_start: RandomStart = None,
    checkpoint: Checkpoint = None,
    force: Force = False,
) -> None:
    """Draw an episode: searched area (magenta), last LiDAR scan (green), path (blue).

    Example: autosearch view data/worlds/subt.h5 --world urban_circuit_practice_03 --steps 400 --out episode.gif
    """
    from toolkit.rollout.config import RolloutConfig, build_config
    from toolkit.rollout.recording import record_episode
    from toolkit.rundir import check_output
    from toolkit.sim.render import save_recording
    from toolkit.worldgen.bank import WorldBank

    check_output(out_file, force=force, folder=False, inputs=[bank_file, checkpoint], option="--out")
    if out_file.suffix.lower() not in (".png", ".gif"):
        raise AutosearchError(f"--out {str(out_file)!r}: give a .png (last frame) or .gif (animation) file")
    if steps is not None and steps < 1 or every < 1:
        raise AutosearchError("--steps and --every must be at least 1")
    if seed < 0 or episode < 0:
        raise AutosearchError("--seed and --episode must be non-negative")
    sim = {"lidar_beams": beams, **({"random_start": random_start} if random_start is not None else {})}
    cfg = build_config(RolloutConfig, policy, {"alpha_range": (alpha, alpha), "seed": seed, "sim": sim,
                                               "checkpoint": str(checkpoint) if checkpoint else None,
                                               "worlds": str(bank_file), "episodes": 1, "envs": 1})
    w = WorldBank.load(bank_file, names=[world])[0]
    rec = record_episode(w, cfg, episode=episode, steps=steps, every=every)
    t = (len(rec.poses) - 1) * cfg.sim.dt
    found = f", {rec.artifacts_found} of {len(w.artifacts)} artifacts" if w.artifacts else ""
    title = (f"{w.name}, {policy}: {rec.searched_m2:,.0f} m² searched{found} in {t:.0f} s"
             + (" (collision)" if rec.terminated else ""))
    save_recording(out_file, rec, title)
    say(f"wrote {out_file}: {title}")
