"""DAgger labels (``collect --expert``): the expert is asked at every observation the
driver acted on, without changing the driver's episodes; labels are stored, read back,
validated, and absent from datasets collected without an expert."""

import json
import shutil

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from cli import app
from tests.dataset.conftest import SIM, collect_to
from tests.dataset.helpers import assert_episode_equal, read_all
from tests.test_cli_worlds import one_line_error
from toolkit.dataset.config import CollectConfig
from toolkit.dataset.reader import RolloutReader
from toolkit.dataset.validate import validate
from toolkit.errors import AutosearchError

runner = CliRunner()


@pytest.fixture(scope="module")
def labelled(tmp_path_factory, bank_file):
    """Random actions labelled by camera frontier (the seed and episodes of ``random_dataset``)."""
    path = tmp_path_factory.mktemp("ds") / "dagger-v0"
    collect_to(path, bank_file, method="random", episodes=8, envs=4, seed=5, expert="camera-frontier")
    return path


def test_an_expert_equal_to_the_driver_labels_its_own_actions(tmp_path, bank_file):
    # camera frontier at a fixed alpha asked beside itself: the labels are the actions
    # taken, the final observation's is NaN (nobody acts there)
    path = tmp_path / "self-v0"
    collect_to(path, bank_file, alpha_range=(0.5, 0.5), expert="camera-frontier")
    assert validate(path).ok
    for ep in read_all(path):
        labels = ep.infos["expert_action"]
        assert labels.dtype == np.float32 and labels.shape == (len(ep) + 1, 2)
        assert np.array_equal(labels[:-1], ep.actions) and np.isnan(labels[-1]).all()


def test_asking_an_expert_leaves_the_driver_s_episodes_alone(labelled, random_dataset):
    # the same random episodes as without an expert, plus labels a planner gives: within
    # the speed limits, and not the random actions
    report = validate(labelled)
    assert report.ok, report.problems
    got, want = read_all(labelled), read_all(random_dataset)
    assert len(got) == len(want) == 8
    for a, b in zip(got, want):
        labels = a.infos.pop("expert_action")
        assert_episode_equal(a, b, skip_attrs=("id", "total_steps"))
        assert np.isfinite(labels[:-1]).all() and np.isnan(labels[-1]).all()
        assert np.all((labels[:-1, 0] >= SIM.v_min - 1e-6) & (labels[:-1, 0] <= SIM.v_max + 1e-6))
        assert np.all(np.abs(labels[:-1, 1]) <= SIM.w_max + 1e-6)
        assert not np.allclose(labels[:-1], a.actions)
    meta = json.loads((labelled / "data/metadata.json").read_text())
    assert meta["policy"]["expert"] == "camera-frontier" and meta["policy"]["frontier"]["replan_interval"] == 10
    assert "expert_action" in meta["info_fields"] and "random rollouts labelled by camera-frontier" in meta["description"]


def test_labels_are_read_with_their_observations(labelled):
    with RolloutReader(labelled) as r:
        assert r.has_expert
        batch = next(r.iter_batches(batch_size=40, seed=1, fields=("observations", "expert_actions", "index")))
        for (k, t), label, lidar in zip(batch["index"], batch["expert_actions"], batch["observations"]["lidar"]):
            ep = r.episode(int(k))
            assert np.array_equal(label, ep.infos["expert_action"][t])
            assert np.array_equal(lidar, ep.observations["lidar"][t])  # the row the label belongs to
        assert np.isfinite(batch["expert_actions"]).all()  # a batch holds acted-on observations only


def test_a_dataset_without_an_expert_has_no_labels(random_dataset):
    meta = json.loads((random_dataset / "data/metadata.json").read_text())
    assert "expert_action" not in meta["info_fields"] and meta["policy"]["expert"] is None
    with h5py.File(random_dataset / "data/main_data.hdf5") as fh:
        assert "expert_action" not in fh["episode_0/infos"]
    with RolloutReader(random_dataset) as r:
        assert not r.has_expert
        with pytest.raises(AutosearchError, match="has no infos/expert_action: collect it with --expert"):
            next(r.iter_batches(batch_size=8, fields=("expert_actions",)))


def test_a_label_missing_mid_episode_is_one_problem(labelled, tmp_path):
    copy = tmp_path / "broken-v0"
    shutil.copytree(labelled, copy)
    with h5py.File(copy / "data/main_data.hdf5", "a") as fh:
        labels = fh["episode_2/infos/expert_action"][()]
        labels[3] = np.nan
        del fh["episode_2/infos/expert_action"]
        fh["episode_2/infos/expert_action"] = labels
    report = validate(copy)
    assert len(report.problems) == 1, report.problems
    assert "episode_2/infos/expert_action has NaN or infinity before the final observation" in report.problems[0]
    with h5py.File(copy / "data/main_data.hdf5", "a") as fh:
        del fh["episode_2/infos/expert_action"]
    assert "episode_2/infos/expert_action is missing" in validate(copy).problems[0]


def test_an_expert_needing_a_checkpoint_is_refused():
    with pytest.raises(AutosearchError, match="--expert 'ppo' needs a checkpoint of its own: use a planner"):
        CollectConfig(method="random", expert="ppo")
    with pytest.raises(AutosearchError, match="unknown method"):
        CollectConfig(method="random", expert="oracle")


def test_cli_collect_with_an_expert(bank_file, tmp_path):
    out = tmp_path / "cli-v0"
    args = ["collect", "--method", "random", "--expert", "map-frontier", "--alpha", "0.5", "--worlds",
            str(bank_file), "--episodes", "2", "--envs", "2", "--max-steps", "15", "--out", str(out), "--threads", "1"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["dataset", "info", str(out)])
    assert r.exit_code == 0 and "policy random labelled by map-frontier, alpha [0.5, 0.5]" in r.stdout, r.output
    with RolloutReader(out) as rd:
        assert rd.has_expert and rd.metadata["policy"]["expert"] == "map-frontier"
        assert rd.episode(0).infos["expert_action"].shape == (16, 2)
    one_line_error(runner.invoke(app, args[:3] + ["--expert", "ppo", "--out", str(tmp_path / "x")]),
                   "needs a checkpoint of its own")
    assert not (tmp_path / "x").exists()
