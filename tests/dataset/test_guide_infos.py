"""Guide values in datasets (``collect --guide``): recorded at every observation the
method acted on, from the state it acted on; read back with their observations;
validated; refused where they would mislead (other guide settings, discrete actions)."""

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
from toolkit.dataset.config import CollectConfig, build_collect_config
from toolkit.dataset.merge import merge_datasets
from toolkit.dataset.reader import RolloutReader
from toolkit.dataset.validate import validate
from toolkit.errors import AutosearchError
from toolkit.frontier.follower import follow_action
from toolkit.frontier.guide import FrontierGuide, GuideConfig
from toolkit.methods import Method, method_names, register
from toolkit.policy import BasePolicy
from toolkit.settings import to_plain
from toolkit.sim.safety import SafetyStop

runner = CliRunner()
GUIDE = GuideConfig(method="camera-frontier")


def follow(values: np.ndarray) -> np.ndarray:
    """(v, w) of a robot that heads for the guide's path: faster when it lies ahead,
    turning towards it; inside the speed limits, so the recorder stores it unclipped.
    Not ``guide-follower``'s action: that one saturates and turns on the spot, and
    behaviour cloning in tests/rl/test_bc.py could not fit it in 60 epochs of 240
    transitions (mean |error| of w / w_max stayed at 0.63); this one is smooth in the
    values."""
    goal = values[:, 3]
    return np.stack([0.25 + 0.2 * values[:, 0] * goal, 1.0 * values[:, 1] * goal], axis=1)


class Follower(BasePolicy):
    """Drives by a guide of its own (``GUIDE``): the planner is deterministic, so a
    collector's guide of the same settings sees the same values."""

    def __init__(self, sim):
        self.guide = FrontierGuide(sim, GUIDE)

    def begin_episodes(self, env_ids, streams):
        self.guide.begin_episodes(env_ids)

    def act(self, obs, sim):
        return follow(self.guide.observe(sim))


def build_follower(sim, cfg):
    return Follower(sim)


if "test-guide-follower" not in method_names():  # a user's own method, through the registry
    register(Method("test-guide-follower", "follows a camera-frontier guide (tests)",
                    "tests.dataset.test_guide_infos:build_follower"))


@pytest.fixture(scope="module")
def guided(tmp_path_factory, bank_file):
    path = tmp_path_factory.mktemp("ds") / "guided-v0"
    collect_to(path, bank_file, method="test-guide-follower", episodes=6, envs=3, guide=GUIDE)
    return path


def test_values_belong_to_the_observation_acted_on(guided):
    # the follower's action at step t is follow(its guide at observation t): the stored
    # row t must give that action back exactly (a row late or early would not); the
    # final observation, where nobody acts, is NaN
    report = validate(guided)
    assert report.ok, report.problems
    episodes = read_all(guided)
    goals = 0
    for ep in episodes:
        g = ep.infos["guide"]
        assert g.dtype == np.float32 and g.shape == (len(ep) + 1, 4) and np.isnan(g[-1]).all()
        np.testing.assert_allclose(ep.actions, follow(g[:-1]), atol=1e-6)
        np.testing.assert_allclose(g[:-1, 0] ** 2 + g[:-1, 1] ** 2, g[:-1, 3], atol=1e-5)  # a unit bearing, or zeros
        goals += int(g[:-1, 3].sum())
    assert goals > 0.5 * sum(len(ep) for ep in episodes)  # rooms to search: a goal most of the time
    meta = json.loads((guided / "data/metadata.json").read_text())
    assert meta["guide"]["method"] == "camera-frontier" and meta["guide"]["plan_resolution"] == 0.5
    assert "guide" in meta["info_fields"] and ", guided by camera-frontier" in meta["description"]


def test_guide_follower_follows_the_guide_it_records(tmp_path, bank_file):
    # collected with a guide of other settings than its default, the shipped follower
    # follows that one: every stored action is the safety stop over follow_action of
    # the stored values and scan (its default guide, 1 m and alpha 0.5, would not give them)
    guide = GuideConfig(method="camera-frontier", alpha=0.3, lookahead=2.0)
    path = tmp_path / "follower-v0"
    collect_to(path, bank_file, method="guide-follower", guide=guide)
    stop, checked = SafetyStop(SIM), 0
    for ep in read_all(path):
        g = ep.infos["guide"][:-1]
        want = stop(ep.observations["lidar"][:-1], follow_action(g, SIM.v_max, SIM.w_max))
        np.testing.assert_allclose(ep.actions, want, atol=1e-5)
        checked += int((g[:, 3] > 0).sum())
    assert checked > 30  # the follower had a goal on most steps


def test_a_guide_follower_expert_labels_by_the_run_s_guide(tmp_path, bank_file):
    # DAgger labels from the follower: camera frontier drives, the follower's label at
    # each step is its action for the recorded guide values (the run's, not its default)
    path = tmp_path / "labelled-v0"
    collect_to(path, bank_file, expert="guide-follower", guide=GuideConfig(method="camera-frontier", lookahead=2.0))
    stop = SafetyStop(SIM)
    for ep in read_all(path):
        g = ep.infos["guide"][:-1]
        want = stop(ep.observations["lidar"][:-1], follow_action(g, SIM.v_max, SIM.w_max))
        np.testing.assert_allclose(ep.infos["expert_action"][:-1], want, atol=1e-5)


def test_a_guide_leaves_the_method_s_episodes_alone(tmp_path, bank_file, cfe_dataset):
    path = tmp_path / "cfe-guided-v0"
    collect_to(path, bank_file, guide=GuideConfig(method="map-frontier", alpha=0.3))
    got, want = read_all(path), read_all(cfe_dataset)
    assert len(got) == len(want) == 6
    for a, b in zip(got, want):
        values = a.infos.pop("guide")
        assert_episode_equal(a, b, skip_attrs=("id", "total_steps"))
        assert np.isfinite(values[:-1]).all() and np.abs(values[:-1]).max() <= 1.0
    with RolloutReader(path) as r:
        assert r.guide == to_plain(GuideConfig(method="map-frontier", alpha=0.3))


def test_values_are_read_with_their_observations(guided, cfe_dataset):
    with RolloutReader(guided) as r:
        batch = next(r.iter_batches(batch_size=40, seed=1, fields=("observations", "guide", "index")))
        for (k, t), values, lidar in zip(batch["index"], batch["guide"], batch["observations"]["lidar"]):
            ep = r.episode(int(k))
            assert np.array_equal(values, ep.infos["guide"][t])
            assert np.array_equal(lidar, ep.observations["lidar"][t])
        assert np.isfinite(batch["guide"]).all()  # acted-on observations only
    with RolloutReader(cfe_dataset) as r:
        assert r.guide is None
        with pytest.raises(AutosearchError, match="has no infos/guide: collect it with --guide"):
            next(r.iter_batches(batch_size=8, fields=("guide",)))


@pytest.mark.parametrize("change, problem", [
    (lambda g: g.__setitem__((3, 0), np.nan), "infos/guide has NaN or infinity before the final observation"),
    (lambda g: g.__setitem__((3, 2), 1.5), "infos/guide has values outside [-1, 1]"),
    (lambda g: g.__setitem__((3, 3), 0.5), "a goal flag (its last column) other than 0 or 1"),
])
def test_a_broken_value_is_one_problem(guided, tmp_path, change, problem):
    copy = tmp_path / "broken-v0"
    shutil.copytree(guided, copy)
    with h5py.File(copy / "data/main_data.hdf5", "a") as fh:
        values = fh["episode_1/infos/guide"][()]
        change(values)
        del fh["episode_1/infos/guide"]
        fh["episode_1/infos/guide"] = values
    report = validate(copy)
    assert len(report.problems) == 1 and problem in report.problems[0], report.problems


def test_merging_keeps_values_of_one_guide_only(guided, cfe_dataset, tmp_path, bank_file):
    both = merge_datasets([guided, cfe_dataset], tmp_path / "m-v0")
    meta = json.loads((both.path / "data/metadata.json").read_text())
    assert "guide" not in meta["info_fields"] and meta["guide"] is None  # not every source has them
    assert validate(both.path).ok
    other = tmp_path / "other-v0"
    collect_to(other, bank_file, episodes=2, guide=GuideConfig(method="camera-frontier", alpha=0.3))
    with pytest.raises(AutosearchError, match="their guide settings differ"):
        merge_datasets([guided, other], tmp_path / "m2-v0")
    assert not (tmp_path / "m2-v0").exists()


def test_guide_option_keeps_the_config_s_other_guide_settings(tmp_path):
    protocol = tmp_path / "p.yaml"
    protocol.write_text("guide: {alpha: 0.3, plan_resolution: 1.0}\nepisodes: 2\n")
    cfg = build_collect_config("camera-frontier", protocol, {"guide": "map-frontier"})
    assert cfg.guide == GuideConfig(method="map-frontier", alpha=0.3, plan_resolution=1.0)
    assert build_collect_config("camera-frontier", protocol).guide.method == "none"  # the file's alone: no method
    with pytest.raises(AutosearchError, match="guide.method 'oracle': use none, camera-frontier or map-frontier"):
        build_collect_config("camera-frontier", protocol, {"guide": "oracle"})


def test_a_guide_with_discrete_actions_is_refused():
    from toolkit.sim.config import SimConfig

    with pytest.raises(AutosearchError, match="--guide needs continuous actions"):
        CollectConfig(method="random", sim=SimConfig(discrete_actions=True), guide=GUIDE)


def test_cli_collect_with_a_guide(bank_file, tmp_path):
    out = tmp_path / "cli-v0"
    args = ["collect", "--method", "random", "--guide", "camera-frontier", "--worlds", str(bank_file), "--episodes",
            "2", "--envs", "2", "--max-steps", "15", "--out", str(out), "--threads", "1"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["dataset", "info", str(out)])
    # random takes no alpha (the guide has its own, in its settings)
    assert r.exit_code == 0 and "policy random guided by camera-frontier, seed 0" in r.stdout, r.output
    with RolloutReader(out) as rd:
        assert rd.guide["method"] == "camera-frontier" and rd.episode(0).infos["guide"].shape == (16, 4)
    one_line_error(runner.invoke(app, args[:3] + ["--guide", "nearest", "--out", str(tmp_path / "x")]),
                   "guide.method 'nearest'")
    assert not (tmp_path / "x").exists()


def test_a_guide_and_an_expert_together(tmp_path, bank_file):
    # camera frontier labelled by itself and guided: both infos, each as alone
    path = tmp_path / "both-v0"
    collect_to(path, bank_file, alpha_range=(0.5, 0.5), episodes=2, expert="camera-frontier", guide=GUIDE)
    assert validate(path).ok
    alone = tmp_path / "guide-v0"
    collect_to(alone, bank_file, alpha_range=(0.5, 0.5), episodes=2, guide=GUIDE)
    for ep, ref in zip(read_all(path), read_all(alone)):
        assert np.array_equal(ep.infos["expert_action"][:-1], ep.actions)
        np.testing.assert_array_equal(ep.infos["guide"], ref.infos["guide"])


def test_d4rl_export_keeps_the_values_of_each_row(guided, tmp_path):
    out = tmp_path / "d4rl.h5"
    r = runner.invoke(app, ["dataset", "export", "--format", "d4rl", str(guided), "--out", str(out)])
    assert r.exit_code == 0, r.output
    with h5py.File(out) as fh:
        np.testing.assert_array_equal(fh["infos/guide"][()],
                                      np.concatenate([e.infos["guide"][:-1] for e in read_all(guided)]))
