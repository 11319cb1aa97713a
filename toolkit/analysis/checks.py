"""What a run folder must hold before the analysis draws a number from it, checked
once, on read (``runs.load_run``): its manifest's simulator settings, every value of
the episodes.csv columns the metrics read, and its curves against the manifest.

Impossible values (a negative area, alpha 7, a level of -3, a duplicated episode id,
text where a number belongs, a time of 0, ``max_steps: 0``) come from a file that was
edited or damaged, not from a run: each is refused with one ``AutosearchError`` line
that names the run, the row and the value, instead of a wrong mean or a traceback.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.rundir import CURVES, EPISODES, MANIFEST, Run

REPAIR = "the file was edited or damaged: rerun the command that wrote the run"

#: Columns read as numbers, per run kind: (name, whole number, lowest value, above it
#: strictly, NaN allowed). The top of ``steps`` and ``time_s`` is the run's budget.
NUMBERS = {
    "eval": (("alpha", False, 0.0, False, True), ("seed", True, 0, False, False), ("episode", True, 0, False, False),
             ("steps", True, 1, False, False), ("searched_m2", False, 0.0, False, False),
             ("time_s", False, 0.0, True, False), ("coverage", False, 0.0, False, False),
             ("collisions", True, 0, False, False), ("start_x", False, None, False, False),
             ("start_y", False, None, False, False), ("start_yaw", False, None, False, False),
             ("artifacts_found", True, 0, False, False), ("artifacts_total", True, 0, False, False)),
    "train": (("episode", True, 0, False, False), ("iteration", True, 0, False, False),
              ("env_steps", True, 0, False, False), ("level", True, 0, False, False),
              ("steps", True, 1, False, False), ("searched_m2", False, 0.0, False, False),
              ("coverage", False, 0.0, False, False)),
}


def check_sim(sim: dict[str, Any], label: str) -> None:
    """The manifest's settings the metrics divide by: a whole ``max_steps`` of at least
    1 and a positive, finite ``dt``, ``camera_range`` and ``v_max``."""
    steps = sim["max_steps"]
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise AutosearchError(f"{label!r}: {MANIFEST} has config.sim.max_steps {steps!r}, not a whole number of at "
                              f"least 1; {REPAIR}")
    for key in ("dt", "camera_range", "v_max"):
        v = sim[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise AutosearchError(f"{label!r}: {MANIFEST} has config.sim.{key} {v!r}, not a positive number; {REPAIR}")


def check_columns(run: Run, kind: str, sim: dict[str, Any], label: str) -> None:
    """Every value of the columns the analysis reads: numbers where numbers belong,
    whole where counted, in range, episode ids once each; the manifest's method and
    episode count."""
    cols = run.columns
    for name, whole, low, strict, nan in NUMBERS[kind]:
        if name not in cols:
            continue
        x = _numbers(cols[name], name, label)
        bad = ~np.isfinite(x) & ~(nan & np.isnan(x))
        _refuse(label, name, x, bad, "not a finite number")
        if whole:
            _refuse(label, name, x, np.isfinite(x) & (x != np.round(x)), "not a whole number")
        if low is not None:
            _refuse(label, name, x, (x <= low) if strict else (x < low),
                    "not positive" if strict else ("negative" if low == 0 else f"below {low:g}"))
    if "alpha" in cols:
        a = np.asarray(cols["alpha"], np.float64)
        _refuse(label, "alpha", a, a > 1, "above 1 (alpha weighs path cost against utility: 0 to 1)")
    budget = sim["max_steps"] * sim["dt"]
    if "steps" in cols:
        _refuse(label, "steps", np.asarray(cols["steps"], np.float64), np.asarray(cols["steps"]) > sim["max_steps"],
                f"above the run's max_steps {sim['max_steps']}")
    if "time_s" in cols:
        t = np.asarray(cols["time_s"], np.float64)
        _refuse(label, "time_s", t, t > budget * (1 + 1e-9), f"longer than the run's budget of {budget:g} s")
    if "artifacts_found" in cols and "artifacts_total" in cols:
        found = np.asarray(cols["artifacts_found"], np.float64)
        _refuse(label, "artifacts_found", found, found > np.asarray(cols["artifacts_total"]),
                "more than the world's artifacts_total")
    if kind == "train" and cols["collision"].dtype != bool:
        c = cols["collision"]
        _refuse(label, "collision", c, ~np.isin(c, (0, 1)) if c.dtype.kind in "iuf" else np.ones(len(c), bool),
                "not True or False")
    worlds = np.asarray(cols["world"]).astype(str)
    _refuse(label, "world", worlds, np.char.str_len(worlds) == 0, "an empty world name")
    ep = np.asarray(cols["episode"])
    order = np.argsort(ep, kind="stable")
    twice = np.zeros(len(ep), bool)
    twice[order[1:]] = ep[order[1:]] == ep[order[:-1]]  # the later rows of an id
    _refuse(label, "episode", ep, twice, "an episode id given twice (each episode has one row)")
    if kind == "eval":
        _check_manifest(run, label)


def _check_manifest(run: Run, label: str) -> None:
    n = run.manifest.get("episodes")
    if isinstance(n, int) and n != len(run):
        raise AutosearchError(f"{label!r}: {MANIFEST} says {n} episodes, {EPISODES} has {len(run)} rows; {REPAIR}")
    if run.method and "method" in run.columns:
        m = np.asarray(run.columns["method"]).astype(str)
        _refuse(label, "method", m, m != run.method, f"not the manifest's method {run.method!r}")


def check_curves(run: Run, sim: dict[str, Any], label: str) -> None:
    """curves.h5 against the manifest: max_steps + 1 columns, its dt, areas and counts
    that are non-negative numbers (NaN after an episode's end)."""
    if not run.curves:
        return
    if not math.isclose(float(run.dt), float(sim["dt"]), rel_tol=1e-9):
        raise AutosearchError(f"{label!r}: {CURVES} has dt {run.dt:g} s, the manifest {sim['dt']:g} s; {REPAIR}")
    for name, arr in run.curves.items():
        if arr.shape[1] != sim["max_steps"] + 1:
            raise AutosearchError(f"{label!r}: {CURVES} {name} has {arr.shape[1]} steps a row, the manifest's "
                                  f"max_steps {sim['max_steps']} gives {sim['max_steps'] + 1}; {REPAIR}")
        with np.errstate(invalid="ignore"):
            bad = np.isinf(arr) | (arr < 0)
        if bad.any():
            row, step = (int(v) for v in np.argwhere(bad)[0])
            value = float(arr[row, step])
            raise AutosearchError(f"{label!r}: {CURVES} {name} row {row + 1} step {step} holds {value:g}, not a "
                                  f"non-negative number; {REPAIR}")


def _numbers(column: np.ndarray, name: str, label: str) -> np.ndarray:
    """The column as float64, or one line naming the first value that is no number."""
    if column.dtype.kind in "iuf":
        return column.astype(np.float64)
    for i, v in enumerate(column.tolist()):
        try:
            float(v)
        except (TypeError, ValueError):
            raise AutosearchError(f"{label!r}: {EPISODES} row {i + 1} has {name} {v!r}, not a number; "
                                  f"{REPAIR}") from None
    return column.astype(np.float64)


def _refuse(label: str, name: str, values: np.ndarray, bad: np.ndarray, why: str) -> None:
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        v = values[i].item() if hasattr(values[i], "item") else values[i]
        shown = f"{v:g}" if isinstance(v, float) else repr(v)
        raise AutosearchError(f"{label!r}: {EPISODES} row {i + 1} has {name} {shown}, {why}; {REPAIR}")
