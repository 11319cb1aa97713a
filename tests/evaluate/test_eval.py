"""Evaluation: runner figures and curves, run directories, the protocol file, CLI errors."""

import csv
import json

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from cli import app
from tests.conftest import REPO
from tests.test_cli_worlds import one_line_error
from toolkit.errors import AutosearchError
from toolkit.evaluate.config import EvalConfig, build_config, load_protocol
from toolkit.evaluate.rundir import write_run
from toolkit.evaluate.runner import COLUMNS, run_eval
from toolkit.sim.config import SimConfig
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.world import World

PAPER = REPO / "data" / "configs" / "paper.yaml"


def two_rooms():
    g = np.ones((24, 40), np.uint8)
    g[1:-1, 1:19] = 0
    g[1:-1, 21:-1] = 0
    g[10:14, 19:21] = 0  # a 2 m door
    return World(g, 0.5, (0.0, 0.0), (2.0, 2.0, 0.0), name="rooms")


@pytest.fixture()
def bank_file(tmp_path):
    path = tmp_path / "b.h5"
    WorldBank([two_rooms()]).save(path)
    return path


@pytest.mark.parametrize("method", ["random", "camera-frontier"])
def test_runner_rows_and_curves(bank_file, method):
    cfg = EvalConfig(method=method, alpha_range=(0.2, 0.8), worlds=str(bank_file), episodes=3, envs=2, seed=1,
                     sim=SimConfig(max_steps=30, crop_size=0))
    result = run_eval(cfg, WorldBank.load(bank_file))
    assert [r["episode"] for r in result.rows] == [0, 1, 2]
    assert result.curves.shape == (3, 31)
    for row, curve in zip(result.rows, result.curves):
        assert set(row) == set(COLUMNS)
        steps = int(round(row["time_s"] / 0.5))
        # the curve starts at the first view and ends at the episode's searched area
        assert not np.isnan(curve[: steps + 1]).any() and np.isnan(curve[steps + 1 :]).all()
        assert curve[steps] == pytest.approx(row["searched_m2"])
        assert np.all(np.diff(curve[: steps + 1]) >= 0)
        assert row["search_speed"] == pytest.approx(row["searched_m2"] / row["time_s"])
        assert row["coverage"] == pytest.approx(row["searched_m2"] / two_rooms().reachable_area_m2)
        if method == "random":
            assert np.isnan(row["alpha"]) and row["decisions"] == 0
        else:
            assert 0.2 <= row["alpha"] <= 0.8 and row["decisions"] >= 1 and row["collisions"] == 0


def test_run_directory_files_and_force(bank_file, tmp_path):
    cfg = EvalConfig(method="random", worlds=str(bank_file), episodes=2, envs=2, sim=SimConfig(max_steps=10, crop_size=0))
    result = run_eval(cfg, WorldBank.load(bank_file))
    run = write_run(tmp_path / "run", cfg, result, argv=["autosearch", "eval"])
    with open(run / "episodes.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 and list(rows[0]) == list(COLUMNS)
    with h5py.File(run / "curves.h5") as fh:
        assert fh["searched_m2"].shape == (2, 11) and fh.attrs["dt"] == 0.5
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["config"]["method"] == "random" and manifest["command"] == ["autosearch", "eval"]
    assert len(manifest["world_bank_sha256"]) == 64 and "numba" in manifest["packages"]
    with pytest.raises(AutosearchError, match="already exists"):
        write_run(tmp_path / "run", cfg, result)
    before = (run / "manifest.json").read_text()
    write_run(tmp_path / "run", cfg, result, force=True, argv=["again"])
    assert (run / "manifest.json").read_text() != before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.h5", "run"]  # no temporary folders left


def test_paper_protocol_file():
    cfe = build_config("camera-frontier", load_protocol(PAPER, "camera-frontier"))
    mfe = build_config("map-frontier", load_protocol(PAPER, "map-frontier"))
    assert cfe.alpha_range == (0.25, 0.75) and mfe.alpha_range == (0.0, 1.0)
    assert cfe.world_names == ("urban_circuit_practice_03",) and cfe.episodes == 64
    assert cfe.sim == SimConfig()  # the paper's robot and sensors are the defaults
    with pytest.raises(AutosearchError, match="no settings for method"):
        load_protocol(PAPER, "teleport")


def test_protocol_with_unknown_setting(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text("episodes: 2\nspeed: 9\nmethods: {random: {}}\n")
    with pytest.raises(AutosearchError, match="unknown setting\\(s\\) speed"):
        load_protocol(p, "random")


runner = CliRunner()


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--method", "teleport"], "unknown method"),
        (["--alpha", "1.5"], "alpha must lie in [0, 1]"),
        (["--alpha-range", "0.8", "0.2"], "LO must not exceed HI"),
        (["--world", "atlantis"], "'atlantis' not in"),
        (["--episodes", "0"], "at least 1"),
    ],
)
def test_eval_bad_options(bank_file, tmp_path, extra, message):
    r = runner.invoke(app, ["eval", "--worlds", str(bank_file), "--out", str(tmp_path / "run"), *extra])
    one_line_error(r, message)
    assert not (tmp_path / "run").exists()


def test_eval_never_overwrites_without_force(bank_file, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "keep.txt").write_text("mine")
    r = runner.invoke(app, ["eval", "--method", "random", "--worlds", str(bank_file), "--episodes", "1",
                            "--envs", "1", "--out", str(run)])
    one_line_error(r, "already exists")
    assert (run / "keep.txt").read_text() == "mine"
