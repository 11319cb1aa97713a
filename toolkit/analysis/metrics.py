"""Metrics of episodes, one definition each (DESIGN.md section 4)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def per_world_summary(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per world (in order of first appearance): episodes, mean and max search speed
    (the paper's A/T, m²/s), mean coverage, collisions and exhausted episodes."""
    out = []
    for name in dict.fromkeys(r["world"] for r in rows):
        sel = [r for r in rows if r["world"] == name]
        speed = np.array([r["search_speed"] for r in sel], np.float64)
        out.append({
            "world": name, "episodes": len(sel), "speed_mean": float(speed.mean()), "speed_max": float(speed.max()),
            "coverage_mean": float(np.mean([r["coverage"] for r in sel])),
            "collisions": int(sum(r["collisions"] for r in sel)), "exhausted": int(sum(r["exhausted"] for r in sel)),
        })
    return out
