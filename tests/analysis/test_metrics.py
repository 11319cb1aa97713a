"""Per-world summaries against hand-computed values."""

import pytest

from toolkit.analysis.metrics import per_world_summary


def test_per_world_summary():
    rows = [
        {"world": "b", "search_speed": 1.0, "coverage": 0.1, "collisions": 0, "exhausted": False},
        {"world": "a", "search_speed": 3.0, "coverage": 0.5, "collisions": 1, "exhausted": False},
        {"world": "b", "search_speed": 2.0, "coverage": 0.3, "collisions": 1, "exhausted": True},
    ]
    b, a = per_world_summary(rows)  # in order of first appearance
    assert b == {"world": "b", "episodes": 2, "speed_mean": 1.5, "speed_max": 2.0,
                 "coverage_mean": pytest.approx(0.2), "collisions": 1, "exhausted": 1}
    assert a["episodes"] == 1 and a["speed_mean"] == 3.0 and a["collisions"] == 1 and a["exhausted"] == 0
