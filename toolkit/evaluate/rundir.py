"""An evaluation's run folder: ``episodes.csv`` (``runner.COLUMNS``), ``curves.h5``
(``searched_m2`` and ``artifacts_found``) and ``manifest.json`` (kind ``eval``: the resolved config, command
line, seed, provenance, world bank SHA-256, wall time, env-steps). Written complete
under a temporary name and swapped in (``toolkit.rundir``)."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from toolkit.evaluate.config import EvalConfig
from toolkit.evaluate.runner import COLUMNS, EvalResult
from toolkit.provenance import file_sha256, provenance
from toolkit.rundir import (CURVES, EPISODES, check_output, is_run, output_dir, write_curves, write_episodes,
                            write_manifest)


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
