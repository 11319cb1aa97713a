"""Summary of a dataset from its metadata and episode attributes (no array is read)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from toolkit.dataset import schema
from toolkit.dataset.reader import RolloutReader
from toolkit.errors import AutosearchError
from toolkit.sim.config import saved_value


def dataset_info(path: str | os.PathLike) -> dict[str, Any]:
    """Episodes, steps, size, policy, simulator, collection state and, per world,
    episodes, steps, mean and max search speed (m²/s), mean coverage and collisions."""
    with RolloutReader(path) as r:
        meta = r.metadata
        if "decisions" in meta and schema.decision_problem(meta["decisions"]):
            raise AutosearchError(f"{str(r.files.root)!r}: {schema.decision_problem(meta['decisions'])}: run "
                                  "'autosearch dataset validate' for every problem")
        attrs = [r.attrs(k) for k in range(len(r))]
        size_bytes = sum(p.stat().st_size for p in r.files.data.rglob("*") if p.is_file())
    steps = int(sum(a.get("total_steps", 0) for a in attrs))
    worlds: dict[str, dict[str, Any]] = {}
    for a in attrs:
        w = worlds.setdefault(str(a.get("world", "?")), {"speeds": [], "coverage": [], "steps": 0, "collisions": 0})
        w["speeds"].append(float(a.get("search_speed", np.nan)))
        w["coverage"].append(float(a.get("coverage", np.nan)))
        w["steps"] += int(a.get("total_steps", 0))
        w["collisions"] += int(bool(a.get("collision", False)))
    per_world = [{"world": name, "episodes": len(w["speeds"]), "steps": w["steps"],
                  "speed_mean": float(np.mean(w["speeds"])), "speed_max": float(np.max(w["speeds"])),
                  "coverage_mean": float(np.mean(w["coverage"])), "collisions": w["collisions"]}
                 for name, w in worlds.items()]
    c = meta.get("collection") or {}
    sim = meta.get("sim_config") or {}
    policy = meta.get("policy") or {}
    speeds = np.array([float(a.get("search_speed", np.nan)) for a in attrs])
    return {
        "path": str(r.files.root),
        "dataset_id": meta.get("dataset_id"),
        "format": f"{meta.get('format')} v{meta.get('format_version')}",
        "description": meta.get("description", ""),
        "episodes": len(attrs),
        "steps": steps,
        "size_mb": size_bytes / 1e6,
        "bytes_per_transition": size_bytes / steps if steps else float("nan"),
        "policy": policy.get("method"),
        "expert": policy.get("expert"),
        "guide": (meta.get("guide") or {}).get("method") if "guide" in (meta.get("info_fields") or {}) else None,
        "alpha_range": policy.get("alpha_range"),
        "decisions": schema.decision_settings(meta.get("decisions")),
        "seed": meta.get("seed"),
        "sim": {k: saved_value(sim, k) for k in ("max_steps", "dt", "lidar_beams", "crop_size", "crop_scales",
                                                 "crop_pooling")},
        "collection": {k: c.get(k) for k in ("episodes_planned", "shard", "complete")},
        "speed_mean": float(np.mean(speeds)) if len(speeds) else float("nan"),
        "speed_max": float(np.max(speeds)) if len(speeds) else float("nan"),
        "worlds": per_world,
    }
