"""The simulator benchmark at another cell size: same layouts, memory per env that
follows the grid."""

import numpy as np

from toolkit.sim.bench import bench_worlds, run_bench


def test_bench_worlds_keep_their_layout_at_another_cell_size():
    fine, coarse = bench_worlds(resolution=0.5), bench_worlds(resolution=1.0)
    assert [w.shape for w in fine] == [(600, 600)] * 4 and [w.shape for w in coarse] == [(300, 300)] * 4
    assert [w.name for w in fine] == [w.name for w in coarse]
    assert [w.start for w in fine] == [w.start for w in coarse]
    # Same layout: the occupied fraction moves by a few points only (walls and rock
    # rounded to whole cells; measured 0.912 vs 0.910 tunnel, 0.676 vs 0.724 urban).
    for f, c in zip(fine, coarse):
        assert abs(c.grid.mean() - f.grid.mean()) < 0.06


def test_run_bench_reports_resolution_and_memory_per_env():
    result = run_bench(num_envs=[4], beams=[8], threads=[1], steps=2, repeats=1, crop_size=8, with_compile=False,
                       resolution=1.0)
    (row,) = result["rows"]
    assert row["resolution"] == 1.0 and row["env_steps_per_s"] > 0
    # three bit planes of 300 * 300 cells = 38 * 38 tiles of 8 bytes, plus a few hundred
    # bytes of state and observations
    planes = 3 * 38 * 38 * 8
    assert planes <= row["bytes_per_env"] < planes + 2_000
    # 600 x 600 cells: three planes of 75 * 75 tiles, the two 8 x 8 float32 crops, the
    # camera's scratch (2 x 2 x 16 float64), then under 1,000 bytes of the rest
    fixed = 3 * 75 * 75 * 8 + 2 * 8 * 8 * 4 + 2 * 2 * 16 * 8
    assert fixed <= result["bytes_per_env_600x600"] < fixed + 1_000


def test_run_bench_without_artifacts_times_one_sim():
    result = run_bench(num_envs=[4], beams=[8], threads=[1], steps=2, repeats=1, crop_size=8, with_compile=False,
                       resolution=1.0, artifacts=0)
    (row,) = result["rows"]
    assert row["env_steps_per_s"] > 0
    assert row["env_steps_per_s_artifacts"] is None and row["artifact_ratio"] is None
    assert result["artifacts_per_world"] == [0, 0, 0, 0]
