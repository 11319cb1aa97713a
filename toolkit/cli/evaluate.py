"""Evaluation command: eval."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.table import Table

from toolkit.cli.app import command, literal, out, progress, say
from toolkit.cli.options import (Alpha, AlphaRange, Beams, Checkpoint, Envs, Force, LidarRange, MaxSteps, Method, Plugins,
                                 Protocol, RandomStart, Seed, Sets, Split, Threads, WorldNames, Worlds, plugins_and_sets,
                                 rollout_overrides)


def print_summary(rows: list[dict], title: str, kinds: dict[str, str] | None = None) -> None:
    """The table of an evaluation's rows: per world, then pooled per world kind
    (``kinds``: world name -> kind) and over all worlds (``analysis.metrics.eval_summary``)."""
    from toolkit.analysis.metrics import eval_summary
    from toolkit.analysis.worldsets import set_label

    table = Table(title=literal(title))
    for col in ("world", "episodes", "searched mean (m²)", "speed mean A/T (m²/s)", "speed max", "coverage mean",
                "collisions", "exhausted", "artifacts mean", "ended by"):
        table.add_column(col, justify="left" if col == "world" else "right")
    summary = eval_summary(rows, kinds)
    for k, s in enumerate(summary):
        last_world = not s["pooled"] and k + 1 < len(summary) and summary[k + 1]["pooled"]
        total = s["artifacts_total"]
        table.add_row(literal(set_label(s["name"], s["worlds"]) if s["pooled"] else s["name"]), str(s["episodes"]),
                      f"{s['searched_mean']:.0f}", f"{s['speed_mean']:.2f}", f"{s['speed_max']:.2f}",
                      f"{s['coverage_mean']:.3f}", str(s["collisions"]), str(s["exhausted"]),
                      f"{s['artifacts_mean']:.1f} of {total:.0f}" if total == round(total)
                      else f"{s['artifacts_mean']:.1f} of {total:.1f}", ended_by(s["ends"]),
                      end_section=last_world, style="bold" if s["pooled"] else None)
    out.print(table)


def ended_by(ends: dict[str, int]) -> str:
    """'time 14, exhausted 2': how many episodes ended for each reason, in
    ``END_REASONS`` order."""
    from toolkit.evaluate.runner import END_REASONS

    return ", ".join(f"{r} {ends[r]}" for r in END_REASONS if ends.get(r))


@command()
def eval(  # noqa: A001 - the command's name
    out_dir: Annotated[Path, typer.Option("--out", help="Run folder to create.")],
    method: Method = "camera-frontier",
    alpha: Alpha = None,
    alpha_range: AlphaRange = None,
    config: Protocol = None,
    worlds: Worlds = None,
    world: WorldNames = None,
    split: Split = None,
    episodes: Annotated[Optional[int], typer.Option(help="Episodes per world.")] = None,
    envs: Envs = None,
    seed: Seed = None,
    max_steps: MaxSteps = None,
    random_start: RandomStart = None,
    checkpoint: Checkpoint = None,
    beams: Beams = None,
    lidar_range: LidarRange = None,
    settings: Sets = None,
    plugins: Plugins = None,
    threads: Threads = None,
    label: Annotated[Optional[str], typer.Option(help="What tables and figures call this run (default: the "
                                                      "method), e.g. 'BC only'.")] = None,
    shard: Annotated[str, typer.Option(help="I/M: run the I-th of M contiguous blocks of the run's episodes (one "
                                            "per machine; 'autosearch eval-join' puts them together).")] = "0/1",
    force: Force = False,
) -> None:
    """Evaluate a method: episodes.csv, curves.h5 and manifest.json in a run folder.

    Example: autosearch eval --config data/configs/paper.yaml --method camera-frontier --out runs/cfe
    """
    from toolkit.evaluate.config import eval_config
    from toolkit.evaluate.run import eval_run
    from toolkit.rollout.config import parse_shard
    from toolkit.threads import set_threads

    sets = plugins_and_sets(plugins, settings)
    overrides, sim = rollout_overrides(worlds, world, split, episodes, envs, seed, alpha, alpha_range, checkpoint,
                                       max_steps, random_start, beams, lidar_range)
    overrides["shard"] = parse_shard(shard)
    cfg = eval_config(method, config, overrides, sim, sets)
    set_threads(threads)
    with progress() as bar:  # inside the bar: an error is the one line printed
        task = bar.add_task(f"{cfg.method}", total=None, last="")
        result = eval_run(cfg, out_dir, force, label, on_plan=lambda total: bar.update(task, total=total),
                          on_episode=lambda r: bar.update(task, advance=1,
                                                          last=f"{r['world']} {r['search_speed']:.2f} m²/s"))
    print_summary(result.rows, f"{cfg.method} -> {out_dir}", result.kinds)
    say(f"{result.env_steps:,} env-steps in {result.seconds:.1f} s ({result.env_steps / result.seconds:,.0f} env-steps/s)")


@command(name="eval-join")
def eval_join(
    shards: Annotated[list[Path], typer.Argument(help="The run folders of every shard of one evaluation.")],
    out_dir: Annotated[Path, typer.Option("--out", help="Run folder to create.")],
    force: Force = False,
) -> None:
    """Join the run folders of an evaluation's shards (eval --shard I/M on several
    machines) into the run folder one machine would have written (episodes.csv byte
    for byte the same).

    Example: autosearch eval-join runs/cfe_shard_*/ --out runs/cfe
    """
    from toolkit.evaluate.join import join_shards
    from toolkit.rundir import read_run

    path = join_shards(shards, out_dir, force)
    run = read_run(path)
    print_summary(run.rows(), f"{run.method} -> {path}")
    say(f"joined {len(shards)} shards: {len(run)} episodes")
