"""The whole study in one command: reproduce."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from toolkit.cli.app import command, err, say
from toolkit.cli.worlds import DEFAULT_SUBT_DIR


@command()
def reproduce(
    out_dir: Annotated[Path, typer.Option("--out", help="Folder of the study (rerunning continues it).")],
    budget: Annotated[str, typer.Option(help="smoke (every step at a small size, about 2-4 minutes) or paper (the "
                                             "paper's episode counts; two 4,000-iteration train_default.yaml runs, "
                                             "about 2.5-3 hours, estimated).")] = "smoke",
    seed: Annotated[int, typer.Option(help="Seed of every step.")] = 0,
    subt_dir: Annotated[Path, typer.Option(help="Folder with the SubT worlds/ and tile_catalog.json.")] = DEFAULT_SUBT_DIR,
    # One thread each by default: with the libraries' defaults (2 threads each) beside
    # another job on a 2-core machine the smoke study ran several times slower (the
    # timing is in docs/results/2026-12-15-reproduce-timing.md).
    threads: Annotated[int, typer.Option(help="numba threads.")] = 1,
    torch_threads: Annotated[int, typer.Option(help="torch threads.")] = 1,
) -> None:
    """Run the whole study: worlds, Fig. 7 runs, frontier rollouts, BC warm start and PPO
    (Fig. 8), held-out evaluations of every method, figures and REPORT.md.

    Example: autosearch reproduce --budget smoke --out outputs/smoke
    """
    from toolkit.reproduce import reproduce as run
    from toolkit.threads import set_threads

    set_threads(threads, torch_threads)
    record = run(budget, out_dir, subt_dir, seed, on_step=lambda s, t: err.print(f"{s}: {t}", markup=False),
                 on_start=lambda b: err.print(f"reproducing the study ({budget}: {b.expected}) in {out_dir}",
                                              markup=False))
    say(f"study ({budget}) finished in {record['wall_s']:.0f} s: {out_dir / 'report' / 'REPORT.md'}")
