"""End to end: a learned frontier selector (``selector`` in the training config) clones
its planner, trains, resumes, and runs as ``ppo-frontier``; ``ppo`` refuses it, and a
selector config with what it cannot use is one line."""

import numpy as np
import torch
import pytest
import yaml
from typer.testing import CliRunner

from cli import app
from tests.rl.conftest import tiny_yaml
from tests.test_cli_worlds import one_line_error
from toolkit.rl.config import load_train_config, rsl_rl_config
from toolkit.rundir import read_run

runner = CliRunner()

SELECTOR = {"method": "camera-frontier", "alpha": 0.25, "candidates": 8, "dim": 16, "heads": 2, "layers": 1,
            "interval": 5}


@pytest.fixture(scope="module")
def selector_run(banks, tmp_path_factory):
    d = tmp_path_factory.mktemp("selector")
    config = tiny_yaml(banks, d / "tiny.yaml")
    data = yaml.safe_load(config.read_text())
    data.update(selector=SELECTOR, warm_start={"expert_decisions": 6, "epochs": 3, "batch_size": 16})
    data["ppo"] = {"num_steps_per_env": 4, "num_mini_batches": 2}
    config.write_text(yaml.safe_dump(data))
    run = d / "run"
    r = runner.invoke(app, ["train", "--config", str(config), "--out", str(run), "--threads", "1",
                            "--torch-threads", "1"])
    assert r.exit_code == 0, r.output
    return config, run, r.stdout


def test_a_selector_clones_its_planner_then_trains(selector_run):
    config, run, out = selector_run
    # 6 envs: 6 clone decisions, then 2 iterations of 4, each decision 5 simulator steps
    assert "warm start: 36 decisions" in out and "agreement with the planner" in out
    assert "finished: 2 iterations, 420 env-steps" in out
    r = read_run(run)
    assert r.manifest["status"] == "finished" and len(r) > 0
    assert (run / "checkpoints" / "bc.pt").exists()
    cfg = load_train_config(config)
    rl = rsl_rl_config(cfg)
    assert rl["obs_groups"]["actor"] == ["candidates", "candidate_mask", "decision"]
    assert rl["algorithm"]["gamma"] == pytest.approx(0.99 ** 5)  # per decision of 5 steps


def test_a_selector_resumes(selector_run, tmp_path):
    import shutil

    _, run, _ = selector_run
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    r = runner.invoke(app, ["train", "--resume", str(copy), "--iterations", "3", "--threads", "1",
                            "--torch-threads", "1"])
    assert r.exit_code == 0, r.output
    assert "finished: 3 iterations" in r.stdout


def test_ppo_frontier_evaluates_the_selector_and_ppo_refuses_it(selector_run, banks, tmp_path):
    _, run, _ = selector_run
    proc, _ = banks
    r = runner.invoke(app, ["eval", "--worlds", str(proc), "--split", "test", "--method", "ppo-frontier",
                            "--checkpoint", str(run), "--episodes", "2", "--envs", "2", "--threads", "1",
                            "--out", str(tmp_path / "ev")])
    assert r.exit_code == 0, r.output
    ev = read_run(tmp_path / "ev")
    assert len(ev) == 2 and (ev.columns["collisions"] == 0).all() and (ev.columns["searched_m2"] > 0).all()
    r = runner.invoke(app, ["eval", "--worlds", str(proc), "--split", "test", "--method", "ppo", "--checkpoint",
                            str(run), "--episodes", "1", "--out", str(tmp_path / "ev2")])
    one_line_error(r, "use --method ppo-frontier")
    assert not (tmp_path / "ev2").exists()


def test_the_selector_decides_on_its_clock_and_draws_its_candidates(selector_run, banks):
    from toolkit.rl.selector_method import SelectorPolicy
    from toolkit.sim.batch import BatchSim
    from tests.rl.conftest import SIM
    from toolkit.worldgen.bank import WorldBank

    _, run, _ = selector_run
    sim = BatchSim(WorldBank.load(banks[0]), SIM, num_envs=2, seed=0)
    obs = sim.reset()
    policy = SelectorPolicy(sim, str(run))
    policy.begin_episodes(np.arange(2), np.zeros(2, np.uint64))
    for _ in range(12):
        obs, *_ = sim.step(policy.act(obs, sim))
    assert policy.chosen.tolist() == [3, 3]  # t = 0, 5, 10
    assert (policy.agreed <= policy.chosen).all()
    marks = [o for o in policy.overlays(0, sim) if o.points and o.colour != (0, 160, 255)]
    shown = int((policy.driver.last.cells[0] >= 0).sum())
    assert shown >= 1 and sum(len(o.xy) for o in marks) == shown


@pytest.mark.parametrize("extra, words", [
    ({"guide": {"method": "camera-frontier"}}, "set guide.method: none"),
    ({"selector": {**SELECTOR, "dim": 15}}, "multiple of selector.heads"),
    ({"selector": {"method": "none"}, "warm_start": {"expert_decisions": 4}}, "set selector.method too"),
])
def test_selector_configs_it_cannot_run_are_one_line(banks, tmp_path, extra, words):
    config = tiny_yaml(banks, tmp_path / "c.yaml")
    data = yaml.safe_load(config.read_text())
    data.update(selector=SELECTOR)
    data.update(extra)
    config.write_text(yaml.safe_dump(data))
    r = runner.invoke(app, ["train", "--config", str(config), "--out", str(tmp_path / "run")])
    one_line_error(r, words)
    assert not (tmp_path / "run").exists()


def test_the_selector_exports_to_onnx_for_any_number_of_candidates(selector_run, tmp_path):
    import onnxruntime as ort
    import torch

    from toolkit.rl.checkpoint import load_checkpoint
    from toolkit.rl.selector_config import checkpoint_selector
    from toolkit.rl.method import build_actor
    from toolkit.rl.selector_config import group_shapes
    from tensordict import TensorDict

    _, run, _ = selector_run
    out = tmp_path / "sel.onnx"
    r = runner.invoke(app, ["export-policy", str(run), "--out", str(out)])
    assert r.exit_code == 0, r.output
    ckpt = load_checkpoint(str(run))
    shapes = group_shapes(checkpoint_selector(ckpt))
    session = ort.InferenceSession(str(out))
    rng = np.random.default_rng(0)
    for k in (3, 8, 20):  # fewer and more than the K it trained with
        feats = rng.normal(size=(4, k, shapes["candidates"][1])).astype(np.float32)
        mask = (rng.random((4, k)) < 0.7).astype(np.float32)
        mask[:, 0] = 1
        dec = rng.random((4, shapes["decision"][0])).astype(np.float32)
        (choice,) = session.run(None, {"candidates": feats, "candidate_mask": mask, "decision": dec})
        obs = TensorDict({"candidates": torch.from_numpy(feats), "candidate_mask": torch.from_numpy(mask),
                          "decision": torch.from_numpy(dec)}, batch_size=[4])
        actor = build_actor(ckpt, obs, 1)
        with torch.no_grad():
            want = actor(obs).numpy()
        assert choice.shape == (4, 1) and (choice == want).all()
        assert (mask[np.arange(4), choice[:, 0].astype(int)] == 1).all()  # never padding


def test_a_selector_runs_with_any_crops_but_not_another_lidar(selector_run, banks):
    import dataclasses

    from tests.rl.conftest import SIM
    from toolkit.errors import AutosearchError
    from toolkit.rl.selector_method import SelectorPolicy
    from toolkit.sim.batch import BatchSim
    from toolkit.worldgen.bank import WorldBank

    _, run, _ = selector_run
    bank = WorldBank.load(banks[0])
    other_crops = dataclasses.replace(SIM, crop_size=16, crop_scales=(1, 4))  # collect's, say: never read
    SelectorPolicy(BatchSim(bank, other_crops, num_envs=1), str(run))
    with pytest.raises(AutosearchError, match="lidar_beams=16 .checkpoint. vs 36"):
        SelectorPolicy(BatchSim(bank, dataclasses.replace(SIM, lidar_beams=36), num_envs=1), str(run))


def test_a_decision_step_sums_the_simulators_rewards_up_to_the_episodes_end(banks):
    import dataclasses

    from tests.rl.conftest import SIM
    from toolkit.rl.decision_env import DecisionVecEnv
    from toolkit.rl.selector_config import SelectorConfig
    from toolkit.sim.batch import BatchSim
    from toolkit.worldgen.bank import WorldBank

    sim = BatchSim(WorldBank.load(banks[0]), dataclasses.replace(SIM, max_steps=12), num_envs=3, seed=2)
    env = DecisionVecEnv(sim, SelectorConfig(method="camera-frontier", interval=5, candidates=4), reward_scale=0.5)
    seen = []
    step = sim.step

    def recording(actions):
        out = step(actions)
        seen.append((out[1].copy(), out[4]["done"].copy()))
        return out

    sim.step = recording
    ends = []
    for k in range(3):  # 12-step episodes: the third decision's interval ends them at step 12
        seen.clear()
        _, rewards, dones, extras = env.step(torch.zeros(3, 1))
        want = np.zeros(3)
        live = np.ones(3, bool)
        for r, done in seen:
            want[live] += r[live]
            live &= ~done
        assert len(seen) == 5
        assert np.allclose(rewards.numpy(), 0.5 * want)
        assert (dones.numpy().astype(bool) == ~live).all()
        ends.append(extras["time_outs"].numpy().copy())
    assert not ends[0].any() and not ends[1].any() and ends[2].all()
    assert len(env.finished) == 3 and all(r["steps"] == 12 for r in env.finished)
