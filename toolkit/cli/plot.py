"""Figure and report commands: plot fig7, plot fig8, plot compare, plot artifacts,
plot sensitivity, report. They read run folders and run no simulation."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from toolkit.cli.app import app, command, say
from toolkit.cli.options import Force

plot = typer.Typer(no_args_is_help=True, help="Figures from run folders (PNG + PDF + JSON sidecar of the inputs).")
app.add_typer(plot, name="plot")

EvalRuns = Annotated[list[Path], typer.Argument(help="Evaluation run folders ('autosearch eval').", show_default=False)]
FigureOut = Annotated[Path, typer.Option("--out", help="PNG to write; a PDF and a JSON of the same stem go beside it.")]
Metric = Annotated[str, typer.Option(help="speed: the paper's A/T; rate: A(T_end)/T_budget (early ends keep their area).")]


def _notes(notes: list[str]) -> None:
    for n in notes:
        say(f"note: {n}")


def _written(out: Path) -> None:
    say(f"wrote {out}, {out.with_suffix('.pdf')}, {out.with_suffix('.json')}")


@command(plot)
def fig7(runs: EvalRuns, out: FigureOut, bins: Annotated[int, typer.Option(help="Alpha bins over [0, 1].")] = 10,
         metric: Metric = "speed", force: Force = False) -> None:
    """Fig. 7: search speed vs alpha of camera-frontier and map-frontier runs.

    Example: autosearch plot fig7 runs/paper_cfe runs/paper_mfe --out fig7.png
    """
    from toolkit.analysis.fig7 import plot_fig7
    from toolkit.analysis.runs import short

    data = plot_fig7(runs, out, bins, metric, force)
    for method, d in data["methods"].items():
        say(f"{short(method)}: {len(d['value'])} episodes, mean {d['overall_mean']:.2f}, max {d['overall_max']:.2f} "
            f"m²/s ({metric})")
    _notes(data["notes"])
    _written(out)


@command(plot)
def fig8(runs: Annotated[list[Path], typer.Argument(help="Training run folders ('autosearch train').",
                                                    show_default=False)],
         out: FigureOut,
         window: Annotated[int, typer.Option(help="Trailing window of the rolling mean and max, in episodes.")] = 1000,
         reference: Annotated[Optional[list[Path]], typer.Option(
             help="Evaluation run whose mean on the training worlds is drawn as a reference (repeat).")] = None,
         metric: Metric = "speed",
         panels: Annotated[str, typer.Option(help="Panels besides all worlds: world, level (curriculum), all "
                                                  "(none), or auto (per world up to 6 worlds, else per level).")]
         = "auto",
         force: Force = False) -> None:
    """Fig. 8: average search speed vs training episodes, per world or level and over all.

    Example: autosearch plot fig8 runs/train_warm runs/train_scratch --reference runs/cfe --out fig8.png
    """
    from toolkit.analysis.fig8 import ALL, plot_fig8

    data = plot_fig8(runs, out, window, reference or [], metric, force, panels)
    for label, per in data["series"].items():
        s = per[ALL]
        say(f"{label}: {s['episode'].size} episodes, last rolling mean {s['mean'][-1]:.2f} m²/s ({metric})")
    _notes(data["notes"])
    _written(out)


@command(plot)
def compare(runs: EvalRuns, out: FigureOut,
            view: Annotated[str, typer.Option(help="Panels: world (one per world), pooled (per world kind and all "
                                                   "worlds), or auto (per world up to 6 worlds, else pooled).")]
            = "auto",
            force: Force = False) -> None:
    """Per world or pooled: search-rate distribution of every method and area-vs-time curves.

    Example: autosearch plot compare runs/cfe runs/mfe runs/oracle runs/random --out compare.png
    """
    from toolkit.analysis.compare import plot_compare

    data = plot_compare(runs, out, force, view)
    for panel, items in data["panels"].items():
        say(f"{panel}: " + ", ".join(f"{d['group'].name} {float(d['rate'].mean()):.2f}" for d in items)
            + " m²/s (mean search rate)")
    _notes(data["notes"])
    _written(out)


@command(plot)
def artifacts(runs: EvalRuns, out: FigureOut, force: Force = False) -> None:
    """Per world: artifacts found against time of every method (median and interquartile band).

    Example: autosearch plot artifacts runs/cfe runs/mfe runs/oracle runs/random --out artifacts.png
    """
    from toolkit.analysis.artifacts import plot_artifacts

    data = plot_artifacts(runs, out, force)
    for world, items in data["worlds"].items():
        say(f"{world}: " + ", ".join(f"{d['group'].name} {float(d['final'].mean()):.1f}" for d in items)
            + f" of {items[0]['total']} artifacts (mean found by the end)")
    _notes(data["notes"])
    _written(out)


@command(plot)
def sensitivity(runs: EvalRuns, out: FigureOut, metric: Metric = "rate", force: Force = False) -> None:
    """CFE/MFE ratio against LiDAR range (and beams), per world kind.

    Example: autosearch plot sensitivity runs/sensitivity/lidar*_camera-frontier_* runs/sensitivity/lidar*_map-frontier_* --out s.png
    """
    from toolkit.analysis.sensitivity import plot_sensitivity

    cells = plot_sensitivity(runs, out, metric, force)
    for c in cells:
        if c["level"] != "world":
            say(f"LiDAR {c['lidar_range']:g} m, {c['lidar_beams']} beams, {c['set']}: CFE {c['cfe'].mean:.2f} / MFE {c['mfe'].mean:.2f} = "
                f"{c['ratio']:.2f} [{c['lo']:.2f}, {c['hi']:.2f}]")
    _written(out)


@command()
def report(runs: Annotated[list[Path], typer.Argument(help="Run folders (evaluations, training runs).",
                                                      show_default=False)],
           out: Annotated[Path, typer.Option("--out", help="Markdown report; its figures are written beside it.")],
           force: Force = False) -> None:
    """A Markdown report: tables beside the paper's figures, figures, provenance.

    Example: autosearch report runs/paper_cfe runs/paper_mfe runs/sensitivity/* --out report/REPORT.md
    """
    from toolkit.analysis.report import write_report

    written = write_report(runs, out, force)
    say(f"wrote {out} and {len(written) - 1} figure files beside it")
