"""``EvalConfig``: one evaluation (a method, its alphas, worlds, episodes per world),
loadable from a protocol file in ``data/configs/`` and overridable from the CLI."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from toolkit.rollout.config import RolloutConfig, build_config, resolve_settings


@dataclasses.dataclass(frozen=True)
class EvalConfig(RolloutConfig):
    """What an evaluation runs: ``episodes`` per world; episode j of the run (on world
    j mod W) is the world's episode j // W. A ``shard`` runs a contiguous block of the
    run's episodes (``eval-join`` puts the shards' run folders together)."""


def eval_config(method: str, protocol: str | Path | None = None, overrides: dict[str, Any] | None = None,
                sim_overrides: dict[str, Any] | None = None, sets: dict[str, Any] | None = None) -> EvalConfig:
    """An EvalConfig from a protocol file's settings for ``method``, ``sets``
    (``--set``) and command-line overrides (None values ignored)."""
    settings = resolve_settings(method, protocol, overrides, sim_overrides, sets)
    return build_config(EvalConfig, method, settings, where=str(protocol) if protocol else "settings")
