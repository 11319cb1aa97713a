"""The simulator commands end to end: view writes pictures, bench prints figures."""

import json

import pytest

from PIL import Image
from typer.testing import CliRunner

from cli import app
from tests.conftest import REPO
from tests.test_cli_worlds import one_line_error

runner = CliRunner()
SUBT = REPO / "data" / "worlds" / "subt.h5"


def test_view_png_and_gif_of_a_shipped_subt_world(tmp_path):
    for name in ("v.png", "v.gif"):
        r = runner.invoke(app, ["view", str(SUBT), "--world", "urban_circuit_practice_03", "--steps", "12",
                                "--every", "3", "--out", str(tmp_path / name)])
        assert r.exit_code == 0, r.output
        assert "m² searched, 0 of 20 artifacts in 6 s" in r.stdout  # 12 steps from the staging area: none yet
    with Image.open(tmp_path / "v.gif") as gif:
        assert gif.n_frames >= 2  # the reset frame and at least one more
    with Image.open(tmp_path / "v.png") as png:
        assert png.size[0] > 300


def test_view_bad_input(tmp_path):
    base = ["view", str(SUBT), "--out", str(tmp_path / "v.png")]
    one_line_error(runner.invoke(app, base + ["--world", "atlantis"]), "'atlantis' not in")
    one_line_error(runner.invoke(app, base + ["--world", "urban_circuit_01", "--policy", "psychic"]), "unknown method")
    one_line_error(runner.invoke(app, ["view", str(SUBT), "--world", "urban_circuit_01", "--out", str(tmp_path / "v.mp3")]),
                   ".png")
    assert not (tmp_path / "v.png").exists()


def test_bench_sim_prints_json_figures():
    r = runner.invoke(app, ["bench", "sim", "--envs", "8", "--beams", "8", "--threads", "1", "--steps", "3",
                            "--repeats", "1", "--crop-size", "8", "--no-compile", "--json"])
    assert r.exit_code == 0, r.output
    result = json.loads(r.stdout)
    (row,) = result["rows"]
    assert row["num_envs"] == 8 and row["beams"] == 8 and row["env_steps_per_s"] > 0
    assert row["artifact_ratio"] == pytest.approx(row["env_steps_per_s_artifacts"] / row["env_steps_per_s"])
    assert row["artifact_cost_fraction"] == pytest.approx(row["artifact_us_per_step"] * 1e-6 * row["env_steps_per_s"] / 8)
    assert result["artifacts_per_world"] == [20, 20, 20, 20]
    assert result["bytes_per_env_600x600"] > 135_000


def test_bench_sim_bad_list():
    one_line_error(runner.invoke(app, ["bench", "sim", "--envs", "many"]), "comma-separated positive integers")


def test_view_a_frontier_episode_draws_its_path(tmp_path):
    out = tmp_path / "cfe.gif"
    r = runner.invoke(app, ["view", str(SUBT), "--world", "urban_circuit_practice_03", "--policy", "camera-frontier",
                            "--steps", "20", "--every", "10", "--out", str(out)])
    assert r.exit_code == 0, r.output
    colours = set()
    with Image.open(out) as gif:
        for k in range(gif.n_frames):
            gif.seek(k)
            colours |= {c for _, c in gif.convert("RGB").getcolors(1 << 20)}
    assert (0, 160, 255) in colours  # the planner's waypoint
    assert (255, 140, 0) in colours  # its planned path (orange), in some frame


def test_bench_frontier_prints_decision_times():
    r = runner.invoke(app, ["bench", "frontier", "--worlds", str(REPO / "data/worlds/procedural.h5"),
                            "--world", "urban100_test_001", "--steps", "40", "--json"])
    assert r.exit_code == 0, r.output
    rows = json.loads(r.stdout)
    assert {row["method"] for row in rows} == {"camera-frontier", "map-frontier", "oracle-camera-frontier",
                                               "oracle-map-frontier"}
    assert all(row["decisions"] >= 2 and row["median_ms"] > 0 for row in rows)  # replans every 10 steps at most
