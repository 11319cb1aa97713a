"""The seconds an env's step spends in each part (``toolkit.rl.step_parts``): each
part's calls and nothing else counted, on a clock that only the parts advance; the
trainer takes them per rollout and ``bench train`` splits the simulator's share by them."""

import numpy as np
import pytest
import torch

from tests.rl.conftest import SIM, room, tiny_config
from toolkit.rl.step_parts import CANDIDATES, GUIDE, PLANNER, SIMULATOR, StepParts
from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig


class Clock:
    """A perf_counter that moves only when a wrapped call adds its cost."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now

    def costing(self, fn, seconds):
        def wrapped(*args, **kwargs):
            self.now += seconds
            return fn(*args, **kwargs)
        return wrapped


def test_parts_sum_until_taken_and_unknown_parts_are_refused():
    parts = StepParts(SIMULATOR, PLANNER)
    parts.add(SIMULATOR, 0.25)
    parts.add(SIMULATOR, 0.5)
    parts.add(PLANNER, 0.125)
    assert parts.take() == {SIMULATOR: 0.75, PLANNER: 0.125}
    assert parts.take() == {SIMULATOR: 0.0, PLANNER: 0.0}
    with pytest.raises(ValueError, match="unknown step parts"):
        StepParts(SIMULATOR, "physics")


def test_a_decision_step_times_the_simulator_the_driver_and_the_candidates(banks, monkeypatch):
    from toolkit.rl import decision_env
    from toolkit.rl.decision_env import DecisionVecEnv
    from toolkit.rl.selector_config import SelectorConfig

    sim = BatchSim([room("a")], SimConfig(**{**SIM.to_dict(), "max_steps": 50}), num_envs=2, seed=1)
    env = DecisionVecEnv(sim, SelectorConfig(method="camera-frontier", interval=5, candidates=4))
    clock = Clock()
    monkeypatch.setattr(decision_env, "perf_counter", clock)
    sim.step = clock.costing(sim.step, 3.0)
    env.driver.act = clock.costing(env.driver.act, 2.0)
    env.driver.observe = clock.costing(env.driver.observe, 7.0)
    env.driver.choose = clock.costing(env.driver.choose, 100.0)  # Python's, in no part
    env.parts.take()
    env.step(torch.zeros(2, 1))
    env.step(torch.zeros(2, 1))
    # two decisions of 5 simulator steps: 10 x 3 s, 10 x 2 s, 2 x 7 s
    assert env.parts.take() == {SIMULATOR: 30.0, PLANNER: 20.0, CANDIDATES: 14.0}


def test_a_guided_step_times_the_simulator_and_the_guide_with_its_safety_stop(monkeypatch):
    from toolkit.frontier.guide import FrontierGuide, GuideConfig
    from toolkit.rl import env as env_module
    from toolkit.rl.env import SearchVecEnv

    sim = BatchSim([room("a")], SimConfig(**{**SIM.to_dict(), "max_steps": 50}), num_envs=2, seed=1)
    guide = FrontierGuide(sim, GuideConfig(method="camera-frontier"))
    env = SearchVecEnv(sim, safety=True, guide=guide)
    clock = Clock()
    monkeypatch.setattr(env_module, "perf_counter", clock)
    sim.step = clock.costing(sim.step, 3.0)
    guide.observe = clock.costing(guide.observe, 5.0)
    env.safety = clock.costing(env.safety, 1.0)
    env.parts.take()
    for _ in range(4):
        env.step(torch.zeros(2, 2))
    assert env.parts.take() == {SIMULATOR: 12.0, GUIDE: 24.0}
    plain = SearchVecEnv(BatchSim([room("a")], SIM, num_envs=2, seed=1))
    plain.step(torch.zeros(2, 2))
    assert list(plain.parts.take()) == [SIMULATOR]  # no guide, no safety stop: no such part to report


def test_bench_train_splits_the_env_step_into_its_parts_and_python(banks):
    from toolkit.rl.bench import run_bench
    from toolkit.rl.selector_config import SelectorConfig

    cfg = tiny_config(banks, envs=4, selector=SelectorConfig(method="camera-frontier", interval=5, candidates=4,
                                                             dim=16, heads=2, layers=1))
    r = run_bench(cfg, iterations=1, warmup=1)
    assert set(r["parts_s"]) == {SIMULATOR, PLANNER, CANDIDATES}
    assert all(t > 0 for t in r["parts_s"].values())
    assert r["python_s"] >= 0
    assert np.isclose(sum(r["parts_s"].values()) + r["python_s"], r["sim_s"])
    total = r["sim_s"] + r["inference_s"] + r["update_s"]
    assert np.isclose(r["parts_share"][CANDIDATES], r["parts_s"][CANDIDATES] / total)
