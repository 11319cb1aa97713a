"""An evaluation's run folder: ``episodes.csv`` (``runner.COLUMNS``), ``curves.h5``
(``searched_m2`` and ``artifacts_found``) and ``manifest.json`` (kind ``eval``: the resolved config, where the
method's code came from, command line, seed, provenance, world bank SHA-256, wall time, env-steps). Written complete
under a temporary name and swapped in (``toolkit.rundir``)."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.evaluate.config import EvalConfig
from toolkit.evaluate.runner import COLUMNS, EvalResult
from toolkit.h5file import new_hdf5
from toolkit.methods import method_source
from toolkit.provenance import file_sha256, provenance
from toolkit.rundir import (CURVES, CURVES_FORMAT, CURVES_VERSION, EPISODES, check_output, is_run, output_dir,
                            write_episodes, write_manifest)


def check_eval_out(path: str | os.PathLike, force: bool, config: EvalConfig) -> Path:
    """Every refusal for an evaluation's ``--out``, before the run starts."""
    return check_output(path, force=force, inputs=[config.worlds, config.checkpoint], replaceable=is_run,
                        what="run folder")


def write_run(path: str | os.PathLike, config: EvalConfig, result: EvalResult, force: bool = False,
              argv: list[str] | None = None, label: str | None = None) -> Path:
    """Write a complete run folder at ``path`` (``label``: what tables call the method)."""
    path = check_eval_out(path, force, config)
    manifest: dict[str, Any] = {
        "kind": "eval",
        "config": config.to_dict(),
        "method_source": method_source(config.method),
        "command": argv if argv is not None else sys.argv,
        "seed": config.seed,
        **provenance(),
        "world_bank_sha256": file_sha256(config.worlds),
        "episodes": len(result.rows),
        "env_steps": result.env_steps,
        "wall_s": result.seconds,
    }
    if label:
        manifest["label"] = label
    if config.checkpoint is not None:
        manifest["checkpoint_sha256"] = file_sha256(config.checkpoint_file)
    with output_dir(path) as tmp:
        write_episodes(tmp / EPISODES, COLUMNS, result.rows)
        curves = {"searched_m2": result.curves}
        if result.artifact_curves is not None:
            curves["artifacts_found"] = result.artifact_curves
        write_curves(tmp / CURVES, config.sim.dt, curves)
        write_manifest(tmp, manifest)
    return path


def write_curves(path: Path, dt: float, arrays: dict[str, np.ndarray]) -> None:
    """``curves.h5``: float32 arrays (episodes, steps + 1), row i = CSV row i."""
    size = sum(np.asarray(a).size * 4 for a in arrays.values()) + (1 << 20)
    with new_hdf5(path, size, "writing curves.h5") as fh:
        fh.attrs["format"] = CURVES_FORMAT
        fh.attrs["format_version"] = CURVES_VERSION
        fh.attrs["dt"] = dt
        for name, arr in arrays.items():
            fh.create_dataset(name, data=np.asarray(arr, np.float32), compression="gzip", compression_opts=4)
