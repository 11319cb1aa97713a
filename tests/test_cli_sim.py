"""The simulator commands end to end: view writes pictures, bench prints figures."""

import json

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
        assert "m² searched" in r.stdout
    with Image.open(tmp_path / "v.gif") as gif:
        assert gif.n_frames >= 2  # the reset frame and at least one more
    with Image.open(tmp_path / "v.png") as png:
        assert png.size[0] > 300


def test_view_bad_input(tmp_path):
    base = ["view", str(SUBT), "--out", str(tmp_path / "v.png")]
    one_line_error(runner.invoke(app, base + ["--world", "atlantis"]), "'atlantis' not in")
    one_line_error(runner.invoke(app, base + ["--world", "urban_circuit_01", "--policy", "psychic"]), "unknown policy")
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
    assert result["bytes_per_env_600x600"] > 135_000


def test_bench_sim_bad_list():
    one_line_error(runner.invoke(app, ["bench", "sim", "--envs", "many"]), "comma-separated positive integers")
