"""Writing a figure: PNG and PDF of the same stem and a sidecar JSON of its inputs,
written together or not at all (``toolkit.rundir.atomic_files``), every refusal checked
before work.

Figures are ``matplotlib.figure.Figure`` objects drawn on the Agg canvas: no pyplot, no
global state, no display needed.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from toolkit.errors import AutosearchError
from toolkit.rundir import atomic_files, check_output

#: Colours per method, the same in every figure.
COLOURS = {"camera-frontier": "tab:blue", "map-frontier": "tab:orange", "oracle-camera-frontier": "tab:green",
           "oracle-map-frontier": "tab:olive", "random": "tab:gray", "ppo": "tab:red"}
DPI = 110
#: Font size of the notes on a figure (points).
NOTE_PT = 7


def colour(method: str, k: int = 0) -> str:
    return COLOURS.get(method, f"C{(k + 4) % 10}")


def figure_paths(out: str | os.PathLike) -> tuple[Path, Path, Path]:
    """(PNG, PDF, JSON sidecar) of ``--out F.png``."""
    out = Path(out)
    if out.suffix.lower() != ".png":
        raise AutosearchError(f"--out {str(out)!r} must name a .png file (a .pdf and a .json of the same stem "
                              "are written beside it)")
    return out, out.with_suffix(".pdf"), out.with_suffix(".json")


def check_figure_out(out: str | os.PathLike, force: bool, inputs: Sequence[str | os.PathLike] = (),
                     option: str = "--out") -> tuple[Path, Path, Path]:
    """Every refusal for a figure's three files, before any work."""
    paths = figure_paths(out)
    for p in paths:
        check_output(p, force=force, folder=False, inputs=inputs, what="figure file", option=option)
    return paths


def new_figure(width: float, height: float):
    """A Figure on the Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def sentence(text: str) -> str:
    """A note (a clause, as ``comparable.differences`` gives them) as a sentence."""
    return f"{text[0].upper()}{text[1:]}."


def draw_notes(fig, notes: Sequence[str]) -> None:
    """Write ``notes`` (sentences: what differs among the runs drawn) at the top of
    ``fig``, in a band the layout keeps free."""
    if not notes:
        return
    import textwrap

    width = int(fig.get_figwidth() * 72 / (NOTE_PT * 0.55))  # characters a line: about 0.55 em each
    lines = [line for n in notes for line in textwrap.wrap(f"Note: {sentence(n)}", width)]
    band = (len(lines) * NOTE_PT * 1.35 + 6) / 72 / fig.get_figheight()
    fig.get_layout_engine().set(rect=(0, 0, 1, 1 - band))
    fig.text(0.01, 1 - 3 / 72 / fig.get_figheight(), "\n".join(lines), ha="left", va="top", fontsize=NOTE_PT,
             color="darkred")


def save_figure(fig, out: str | os.PathLike, sidecar: dict[str, Any]) -> tuple[Path, Path, Path]:
    """Write ``out`` (PNG), its PDF and its JSON sidecar, all three or none
    (``toolkit.rundir.atomic_files``)."""
    paths = figure_paths(out)
    with atomic_files(paths) as tmp:
        write_figure(fig, out, sidecar, tmp)
    return paths


def write_figure(fig, out: str | os.PathLike, sidecar: dict[str, Any],
                 tmp: Mapping[Path, Path]) -> tuple[Path, Path, Path]:
    """Write the figure files of ``out`` into their temporaries ``tmp`` of an
    ``atomic_files`` block that holds them (a report writes its figures and itself in
    one); return the three targets."""
    png, pdf, side = figure_paths(out)
    fig.savefig(tmp[png], format="png", dpi=DPI)
    # No creation date in the PDF: the same runs give the same bytes.
    fig.savefig(tmp[pdf], format="pdf", metadata={"CreationDate": None})
    tmp[side].write_text(json.dumps(sidecar, indent=2, sort_keys=True, allow_nan=False) + "\n")
    return png, pdf, side


def json_floats(x) -> list[float | None]:
    """Floats for a JSON sidecar (JSON has no NaN: NaN and infinity become null)."""
    import math

    return [float(v) if math.isfinite(v) else None for v in x]
