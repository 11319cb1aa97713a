"""``selector.driver: guide``: a learned selector's choices driven by ``guide-follower``'s
controller. Taking the planner's own choice at every step, it is ``guide-follower``
step for step; a choice it is handed is the guide's goal; the setting travels with
checkpoints and decision datasets, and what lacks it was driven by the planner."""

import dataclasses

import numpy as np
import pytest
from typer.testing import CliRunner

from cli import app
from tests.rl.conftest import SIM, collect_decisions
from tests.test_cli_worlds import one_line_error
from toolkit.dataset.schema import decision_settings
from toolkit.errors import AutosearchError
from toolkit.frontier.follower import GuideFollower
from toolkit.frontier.guide import GuideConfig
from toolkit.rl.decisions import SelectorDriver
from toolkit.rl.selector_config import SelectorConfig, checkpoint_selector
from toolkit.rl.selector_method import SelectorPolicy
from toolkit.sim.batch import BatchSim
from toolkit.worldgen.bank import WorldBank

runner = CliRunner()

GUIDED = SelectorConfig(method="camera-frontier", alpha=0.25, candidates=8, interval=1, driver="guide")


def _sim(banks, n=3, steps=60):
    return BatchSim(WorldBank.load(banks[0]), dataclasses.replace(SIM, max_steps=steps, random_start=True),
                    num_envs=n, seed=4)


@pytest.mark.parametrize("clearance", [0.3, 0.02])
def test_the_guide_driver_taking_the_planners_choice_is_guide_follower_step_for_step(banks, clearance):
    # Deciding every step, each plan is forced to the choice the guide's planner makes
    # itself, and guide-follower replanning every step (its guide's path at the same
    # clearance) makes the same plans.
    runs = []
    selector = dataclasses.replace(GUIDED, clearance=clearance)
    guide = GuideConfig(method="camera-frontier", alpha=0.25, replan_interval=1, clearance=clearance)
    for make in (lambda s: SelectorPolicy(s, selector=selector), lambda s: GuideFollower(s, guide)):
        sim = _sim(banks)
        obs = sim.reset()
        policy = make(sim)
        policy.begin_episodes(np.arange(3), np.zeros(3, np.uint64))
        actions, poses = [], []
        for _ in range(40):
            a = policy.act(obs, sim)
            actions.append(a.copy())
            obs, *_ = sim.step(a)
            poses.append(sim.pose.copy())
        runs.append((np.array(actions), np.array(poses), sim.searched_cells.copy()))
    (a0, p0, s0), (a1, p1, s1) = runs
    assert np.abs(a0).sum() > 0 and (s0 > 0).all()
    assert np.array_equal(a0, a1) and np.array_equal(p0, p1) and np.array_equal(s0, s1)


def test_a_choice_handed_to_the_guide_driver_is_the_guides_goal(banks):
    sim = _sim(banks, n=4)
    sim.reset()
    driver = SelectorDriver(sim, dataclasses.replace(GUIDED, interval=5))
    driver.begin_episodes(np.arange(4))
    rows = np.ones(4, bool)
    for _ in range(12):  # let the robots map some of their rooms first
        sim.step(driver.act(sim))
    driver.observe(sim, rows)
    last = driver.last
    real = last.mask > 0
    picks = real.sum(1) - 1  # the last real candidate: the farthest by the search's order
    assert (last.count > 1).any(), "the rooms should show several candidates"
    driver.choose(rows, picks)
    actions = driver.act(sim)
    st = driver.planner.state
    for i in np.flatnonzero(last.count > 0):
        assert st.waypoint[i] == last.cells[i, picks[i]]
        assert st.path[i, st.path_len[i] - 1] == last.cells[i, picks[i]]  # the path ends at the choice
    v_max, w_max = sim.config.v_max, sim.config.w_max
    assert (np.abs(actions[:, 1]) <= w_max + 1e-9).all() and (actions[:, 0] <= v_max + 1e-9).all()


def test_a_driver_it_does_not_know_is_one_line_and_old_settings_were_the_planners():
    with pytest.raises(AutosearchError, match="selector.driver 'wheels': use planner or guide"):
        SelectorConfig(method="camera-frontier", driver="wheels")
    # checkpoints and datasets from before the setting
    assert checkpoint_selector({"config": {"selector": {"method": "camera-frontier"}}}).driver == "planner"
    assert decision_settings({"method": "camera-frontier", "candidates": 8})["driver"] == "planner"
    assert decision_settings({"driver": "guide"})["driver"] == "guide"
    # ... and from before the guide driver's clearance, which was the guide's 0.3 m
    assert checkpoint_selector({"config": {"selector": {"method": "camera-frontier"}}}).clearance == 0.3
    assert decision_settings({"driver": "guide"})["clearance"] == 0.3
    # ... and from before the far utilities, which showed none
    assert checkpoint_selector({"config": {"selector": {"driver": "guide"}}}).far_utility == 0.0
    assert decision_settings({"method": "camera-frontier"})["far_utility"] == 0.0
    with pytest.raises(AutosearchError, match="selector.clearance must be 0 or more, got -0.1"):
        SelectorConfig(method="camera-frontier", clearance=-0.1)


def test_collect_records_the_driver_and_a_selector_refuses_another_drivers_decisions(banks, tmp_path):
    from toolkit.dataset.reader import RolloutReader
    from toolkit.dataset.validate import validate
    from toolkit.rl.selector_bc import check_datasets

    proc, _ = banks
    out = tmp_path / "gf-dec-v0"
    r = collect_decisions(proc, out, "decisions.driver=guide", "decisions.clearance=0.02")
    assert r.exit_code == 0, r.output
    assert validate(out).ok, validate(out).problems
    with RolloutReader(out) as reader:
        assert reader.metadata["decisions"]["driver"] == "guide"
        assert reader.metadata["decisions"]["clearance"] == 0.02
        assert "guide-follower's controller driving, clearance 0.02 m" in reader.metadata["description"]
    r = runner.invoke(app, ["dataset", "info", str(out)])
    assert r.exit_code == 0 and "driven by the guide at 0.02 m clearance" in r.stdout
    sel = SelectorConfig(method="camera-frontier", alpha=0.25, candidates=8, interval=5, driver="guide",
                         clearance=0.02)
    sim_cfg = dataclasses.replace(SIM, lidar_beams=16, max_steps=30)
    check_datasets([out], sel, sim_cfg)  # its own driver: accepted
    with pytest.raises(AutosearchError, match="driver 'guide' .dataset. vs 'planner'"):
        check_datasets([out], dataclasses.replace(sel, driver="planner"), sim_cfg)
    with pytest.raises(AutosearchError, match=r"clearance 0.02 \(dataset\) vs 0.3"):
        check_datasets([out], dataclasses.replace(sel, clearance=0.3), sim_cfg)
    r = runner.invoke(app, ["collect", "--worlds", str(proc), "--method", "camera-frontier", "--alpha", "0.25",
                            "--decisions", "8", "--episodes", "1", "--set", "decisions.driver=car",
                            "--out", str(tmp_path / "bad")])
    one_line_error(r, "decisions.driver 'car': use planner or guide")
    assert not (tmp_path / "bad").exists()
