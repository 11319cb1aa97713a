"""Evaluation command: eval."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.table import Table

from toolkit.cli.app import command, literal, out, progress, say
from toolkit.cli.options import (Alpha, AlphaRange, Checkpoint, Envs, Force, MaxSteps, Method, Protocol, RandomStart,
                                 Seed, Split, Threads, WorldNames, Worlds, rollout_overrides)
from toolkit.errors import AutosearchError


def print_summary(rows: list[dict], title: str, kinds: dict[str, str] | None = None) -> None:
    """The table of an evaluation's rows: per world, then pooled per world kind
    (``kinds``: world name -> kind) and over all worlds (``analysis.metrics.eval_summary``)."""
    from toolkit.analysis.metrics import eval_summary
    from toolkit.analysis.worldsets import set_label

    table = Table(title=literal(title))
    for col in ("world", "episodes", "searched mean (m²)", "speed mean A/T (m²/s)", "speed max", "coverage mean",
                "collisions", "exhausted", "artifacts mean"):
        table.add_column(col, justify="left" if col == "world" else "right")
    summary = eval_summary(rows, kinds)
    for k, s in enumerate(summary):
        last_world = not s["pooled"] and k + 1 < len(summary) and summary[k + 1]["pooled"]
        total = s["artifacts_total"]
        table.add_row(literal(set_label(s["name"], s["worlds"]) if s["pooled"] else s["name"]), str(s["episodes"]),
                      f"{s['searched_mean']:.0f}", f"{s['speed_mean']:.2f}", f"{s['speed_max']:.2f}",
                      f"{s['coverage_mean']:.3f}", str(s["collisions"]), str(s["exhausted"]),
                      f"{s['artifacts_mean']:.1f} of {total:.0f}" if total == round(total)
                      else f"{s['artifacts_mean']:.1f} of {total:.1f}",
                      end_section=last_world, style="bold" if s["pooled"] else None)
    out.print(table)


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
    threads: Threads = None,
    label: Annotated[Optional[str], typer.Option(help="What tables and figures call this run (default: the "
                                                      "method), e.g. 'BC only'.")] = None,
    force: Force = False,
) -> None:
    """Evaluate a method: episodes.csv, curves.h5 and manifest.json in a run folder.

    Example: autosearch eval --config data/configs/paper.yaml --method camera-frontier --out runs/cfe
    """
    from toolkit.evaluate.config import eval_config
    from toolkit.evaluate.rundir import check_eval_out, write_run
    from toolkit.evaluate.runner import check_eval_memory, run_eval
    from toolkit.threads import set_threads

    if label is not None and (not label.strip() or len(label) > 100 or not label.isprintable()):
        raise AutosearchError("--label must be 1 to 100 printable characters")
    overrides, sim = rollout_overrides(worlds, world, split, episodes, envs, seed, alpha, alpha_range, checkpoint,
                                       max_steps, random_start)
    cfg = eval_config(method, config, overrides, sim)
    check_eval_out(out_dir, force, cfg)
    set_threads(threads)
    bank = cfg.load_worlds()
    check_eval_memory(cfg, len(bank))
    try:
        with progress() as bar:
            task = bar.add_task(f"{cfg.method}", total=cfg.episodes * len(bank), last="")
            result = run_eval(cfg, bank, on_episode=lambda r: bar.update(
                task, advance=1, last=f"{r['world']} {r['search_speed']:.2f} m²/s"))
            write_run(out_dir, cfg, result, force, label=label)  # inside the bar: a write error is the one line printed
    except KeyboardInterrupt as exc:
        exc.add_note(f"nothing was written: a run folder is written once all its episodes are done, and "
                     f"{str(out_dir)!r} was left as it was")
        raise
    print_summary(result.rows, f"{cfg.method} -> {out_dir}", {w.name: w.kind for w in bank})
    say(f"{result.env_steps:,} env-steps in {result.seconds:.1f} s ({result.env_steps / result.seconds:,.0f} env-steps/s)")
