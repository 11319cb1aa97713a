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
from toolkit.evaluate.config import EvalConfig, eval_config
from toolkit.evaluate.rundir import write_run
from toolkit.evaluate.runner import COLUMNS, run_eval
from toolkit.rollout.config import load_protocol
from toolkit.rundir import read_run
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
    assert all(r["seed"] == 1 for r in result.rows)
    assert result.curves.shape == (3, 31)
    for row, curve in zip(result.rows, result.curves):
        assert set(row) == set(COLUMNS)
        steps = row["steps"]
        assert row["time_s"] == steps * 0.5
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
        # why it ended: a collision cuts the episode short, the time limit does not
        assert row["end_reason"] == ("collision" if row["collisions"] else "exhausted" if row["exhausted"] else "time")
        assert (row["end_reason"] == "collision") == (steps < 30)


def test_end_reasons_by_hand():
    from toolkit.evaluate.runner import END_REASONS, end_reason

    assert [end_reason(*f) for f in ((True, True, True), (False, True, True), (False, True, False),
                                     (False, False, True))] == ["collision", "map complete", "exhausted", "time"]
    assert END_REASONS == ("time", "exhausted", "map complete", "collision")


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
    cfe = eval_config("camera-frontier", PAPER)
    mfe = eval_config("map-frontier", PAPER)
    assert cfe.alpha_range == (0.25, 0.75) and mfe.alpha_range == (0.0, 1.0)
    assert cfe.world_names == ("urban_circuit_practice_03",) and cfe.episodes == 64
    assert cfe.sim == SimConfig()  # the paper's robot and sensors are the defaults
    with pytest.raises(AutosearchError, match="unknown method 'teleport'"):
        eval_config("teleport", PAPER)
    assert load_protocol(PAPER, "ppo-safe")["world_names"] == ["urban_circuit_practice_03"]  # not listed: top level


def test_protocol_with_unknown_setting(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text("episodes: 2\nspeed: 9\nmethods: {random: {}}\n")
    with pytest.raises(AutosearchError, match="unknown setting\\(s\\) speed"):
        eval_config("random", p)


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


def test_a_shipped_protocol_runs_from_any_folder_with_core_overrides(tmp_path, monkeypatch):
    # its world bank is read beside the config file, not from the current folder; --set
    # and --beams reach the simulator, --out creates its missing parents
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "runs" / "cfe"
    r = runner.invoke(app, ["eval", "--config", str(REPO / "data/configs/heldout_procedural.yaml"), "--world",
                            "tunnel100_test_000", "--episodes", "1", "--envs", "1", "--max-steps", "4", "--beams", "24",
                            "--set", "sim.lidar_range=30", "--set", "frontier.clearance=0.1", "--threads", "1",
                            "--out", str(out)])
    assert r.exit_code == 0, r.output
    cfg = json.loads((out / "manifest.json").read_text())["config"]
    assert cfg["worlds"] == str(REPO / "data" / "worlds" / "procedural.h5")
    assert cfg["sim"]["lidar_beams"] == 24 and cfg["sim"]["lidar_range"] == 30 and cfg["frontier"]["clearance"] == 0.1
    assert cfg["alpha_range"] == [0.25, 0.75]  # camera frontier takes one: the file's
    one_line_error(runner.invoke(app, ["eval", "--worlds", str(REPO / "data/worlds/procedural.h5"), "--set",
                                       "sim.lidar_beam=3", "--out", str(tmp_path / "x")]),
                   "unknown setting(s) lidar_beam in settings.sim")


# --- one rollout driver: the episodes do not depend on the batch size ------------------
def corridor():
    g = np.ones((12, 48), np.uint8)
    g[4:8, 1:-1] = 0  # a 2 m corridor: random actions soon hit a wall
    g[1:11, 40:47] = 0
    return World(g, 0.5, (0.0, 0.0), (1.5, 3.0, 0.0), name="corridor")


@pytest.fixture()
def two_world_bank(tmp_path):
    path = tmp_path / "two.h5"
    WorldBank([two_rooms(), corridor()]).save(path)
    return path


@pytest.mark.parametrize("method, alpha", [("camera-frontier", (0.25, 0.75)), ("random", (0.5, 0.5))])
def test_same_config_same_files_whatever_the_number_of_envs(two_world_bank, tmp_path, method, alpha):
    # Episode j runs on world j mod 2 with streams j: with 1, 3 or 16 envs (more envs
    # than episodes, idle slots, episodes finishing out of order) the run folders'
    # episodes.csv and curves.h5 hold the same values.
    runs = []
    for envs in (1, 3, 16):
        cfg = EvalConfig(method=method, alpha_range=alpha, worlds=str(two_world_bank), episodes=5, envs=envs,
                         seed=4, sim=SimConfig(max_steps=40, crop_size=0, random_start=True))
        result = run_eval(cfg, WorldBank.load(two_world_bank))
        runs.append(read_run(write_run(tmp_path / f"e{envs}", cfg, result, argv=["x"])))
    first = runs[0]
    assert len(first) == 10 and first.columns["world"].tolist() == ["rooms"] * 5 + ["corridor"] * 5
    assert first.columns["episode"].tolist() == [0, 2, 4, 6, 8, 1, 3, 5, 7, 9]
    for other in runs[1:]:
        assert (tmp_path / "e1" / "episodes.csv").read_text() == (other.path / "episodes.csv").read_text()
        assert np.array_equal(first.curves["searched_m2"], other.curves["searched_m2"], equal_nan=True)
    if method == "random":
        assert first.columns["collisions"].sum() > 0  # the corridor makes random actions crash


def test_random_starts_differ_per_episode_and_match_across_methods(two_world_bank):
    # With --random-start each episode draws its own start from its sim stream, so a
    # deterministic method at a fixed alpha does not repeat one episode, and every
    # method starts episode j at the same pose.
    starts = {}
    for method in ("camera-frontier", "map-frontier", "random"):
        cfg = EvalConfig(method=method, alpha_range=(0.5, 0.5), worlds=str(two_world_bank), episodes=4, envs=3,
                         seed=2, sim=SimConfig(max_steps=30, crop_size=0, random_start=True))
        rows = run_eval(cfg, WorldBank.load(two_world_bank)).rows
        starts[method] = [(r["episode"], r["start_x"], r["start_y"], r["start_yaw"]) for r in rows]
        if method == "camera-frontier":
            assert len({(r["start_x"], r["start_y"]) for r in rows if r["world"] == "rooms"}) == 4
            assert len({r["searched_m2"] for r in rows if r["world"] == "rooms"}) > 1
    assert starts["camera-frontier"] == starts["map-frontier"] == starts["random"]
    fixed = run_eval(EvalConfig(method="camera-frontier", worlds=str(two_world_bank), episodes=2, envs=2,
                                sim=SimConfig(max_steps=5, crop_size=0)), WorldBank.load(two_world_bank)).rows
    assert {(r["start_x"], r["start_y"]) for r in fixed if r["world"] == "rooms"} == {(2.0, 2.0)}


def test_cli_random_start_and_max_steps(bank_file, tmp_path):
    r = runner.invoke(app, ["eval", "--method", "random", "--worlds", str(bank_file), "--episodes", "3",
                            "--envs", "2", "--max-steps", "7", "--random-start", "--out", str(tmp_path / "run")])
    assert r.exit_code == 0, r.output
    run = read_run(tmp_path / "run")
    assert run.kind == "eval" and run.method == "random" and run.manifest["config"]["sim"]["random_start"] is True
    assert run.curves["searched_m2"].shape == (3, 8) and run.dt == 0.5
    assert len(set(run.columns["start_x"].tolist())) == 3


def test_artifact_columns_and_curves(tmp_path):
    from toolkit.worldgen.artifacts import Artifact

    # one artifact 2.25 m straight ahead of the start (in view at the reset), one in
    # each room out of that first view
    arts = (Artifact("Gas", 4.25, 2.25), Artifact("Vent", 8.25, 10.25), Artifact("Rescue Randy Sitting", 17.25, 9.25))
    world = World(two_rooms().grid, 0.5, (0.0, 0.0), (2.0, 2.0, 0.0), name="rooms", artifacts=arts)
    path = tmp_path / "a.h5"
    WorldBank([world]).save(path)
    cfg = EvalConfig(method="oracle-camera-frontier", alpha_range=(0.5, 0.5), worlds=str(path), episodes=2, envs=2,
                     sim=SimConfig(max_steps=400, crop_size=0))
    result = run_eval(cfg, WorldBank.load(path))
    assert result.artifact_curves.shape == (2, 401)
    for row, curve in zip(result.rows, result.artifact_curves):
        steps = row["steps"]
        assert row["artifacts_total"] == 3
        assert curve[0] == 1  # the one in view from the start
        assert not np.isnan(curve[: steps + 1]).any() and np.isnan(curve[steps + 1 :]).all()
        assert np.all(np.diff(curve[: steps + 1]) >= 0) and curve[steps] == row["artifacts_found"]
        # the oracle searches both rooms (almost) completely, so it finds all three
        assert row["coverage"] > 0.95 and row["artifacts_found"] == 3
    run = write_run(tmp_path / "run", cfg, result, argv=["autosearch", "eval"])
    back = read_run(run)
    assert back.columns["artifacts_found"].tolist() == [3, 3] and back.columns["artifacts_total"].tolist() == [3, 3]
    assert np.array_equal(back.curves["artifacts_found"], result.artifact_curves, equal_nan=True)
