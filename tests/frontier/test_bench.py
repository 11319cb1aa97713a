"""The planner benchmark's default worlds."""

import pytest

from tests.conftest import REPO
from toolkit.errors import AutosearchError
from toolkit.frontier.bench import bench_worlds

BANKS = REPO / "data" / "worlds"


def test_default_bench_worlds_are_a_300_m_tunnel_and_urban_test_world():
    worlds = bench_worlds(BANKS / "procedural.h5")
    assert [w.kind for w in worlds] == ["tunnel", "urban"]
    assert all(w.shape == (600, 600) and w.split == "test" for w in worlds)
    assert [w.name for w in bench_worlds(BANKS / "subt.h5", ["urban_circuit_01"])] == ["urban_circuit_01"]
    with pytest.raises(AutosearchError, match="no 600 x 600-cell test worlds"):
        bench_worlds(BANKS / "subt.h5")
