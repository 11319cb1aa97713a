"""End to end: train -> eval / view / collect with --method ppo -> export-policy, resume,
and bad options as one line."""

import json
import shutil

import numpy as np
import pytest
import torch
import yaml
from typer.testing import CliRunner

from cli import app
from tests.rl.conftest import SIM, tiny_yaml
from tests.test_cli_worlds import one_line_error
from toolkit.frontier.guide import GuideConfig
from toolkit.rl.trainer import TRAIN_COLUMNS
from toolkit.rundir import read_run

runner = CliRunner()


@pytest.fixture(scope="module")
def trained(banks, tmp_path_factory):
    d = tmp_path_factory.mktemp("train")
    config = tiny_yaml(banks, d / "tiny.yaml")
    run = d / "run"
    r = runner.invoke(app, ["train", "--config", str(config), "--out", str(run), "--threads", "1",
                            "--torch-threads", "1"])
    assert r.exit_code == 0, r.output
    assert "finished: 2 iterations, 120 env-steps" in r.stdout
    return config, run


def test_run_folder(trained):
    _, run = trained
    r = read_run(run)
    assert r.kind == "train" and r.manifest["status"] == "finished" and r.manifest["iterations"] == 2
    assert list(r.columns) == list(TRAIN_COLUMNS) and len(r) > 0
    assert set(r.columns["world"].tolist()) <= {"easy_a", "hard_a", "big_easy", "subt_a"}
    assert (np.diff(r.columns["episode"]) == 1).all() and r.columns["steps"].max() <= SIM.max_steps
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["latest.pt", "model_000001.pt",
                                                                       "model_000002.pt"]
    assert yaml.safe_load((run / "config.yaml").read_text())["envs"] == 6
    assert any((run / "tb").iterdir())


def test_eval_view_collect_and_export_the_policy(trained, banks, tmp_path):
    _, run = trained
    proc, _ = banks
    ckpt = str(run / "checkpoints" / "latest.pt")
    base = ["--method", "ppo", "--checkpoint", ckpt, "--worlds", str(proc), "--world", "easy_a"]
    r = runner.invoke(app, ["eval", *base[:3], str(run), *base[4:], "--episodes", "3", "--envs", "2", "--out",
                            str(tmp_path / "ev")])  # a run folder stands for its latest checkpoint
    assert r.exit_code == 0, r.output
    ev = read_run(tmp_path / "ev")
    assert ev.method == "ppo" and len(ev) == 3 and ev.manifest["config"]["sim"]["lidar_beams"] == 16
    assert len(ev.manifest["checkpoint_sha256"]) == 64
    r = runner.invoke(app, ["eval", *base, "--method", "ppo-safe", "--episodes", "2", "--envs", "2", "--out",
                            str(tmp_path / "safe")])
    assert r.exit_code == 0, r.output
    safe = read_run(tmp_path / "safe")
    assert safe.method == "ppo-safe" and safe.columns["collisions"].sum() == 0
    # the fallback: never stalled it is the policy, episode for episode; always stalled
    # (a one-step window no step fills) the planner drives every step after the first
    for name, rule in (("never", {"stall_m2": 0.0}), ("always", {"window_s": 0.5, "stall_m2": 1e9,
                                                                 "handback_m2": 1e9})):
        (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump({"fallback": rule}))
        r = runner.invoke(app, ["eval", *base, "--method", "ppo-fallback", "--config", str(tmp_path / f"{name}.yaml"),
                                "--episodes", "2", "--envs", "2", "--out", str(tmp_path / name)])
        assert r.exit_code == 0, r.output
    never, always = read_run(tmp_path / "never"), read_run(tmp_path / "always")
    assert never.manifest["config"]["fallback"]["stall_m2"] == 0.0
    assert never.columns["searched_m2"].tolist() == ev.columns["searched_m2"][:2].tolist()
    assert (never.columns["decisions"] == 0).all() and (always.columns["alpha"] == 0.5).all()
    assert (always.columns["decisions"] == always.columns["steps"] - 1).all()
    r = runner.invoke(app, ["view", str(proc), "--world", "easy_a", "--policy", "ppo", "--checkpoint", str(run),
                            "--beams", "16", "--out", str(tmp_path / "v.png")])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["collect", *base, "--episodes", "2", "--envs", "2", "--out", str(tmp_path / "ppo-v0")])
    assert r.exit_code == 0, r.output
    # export: the TorchScript module, fed the Gymnasium observation as it is, acts as --method ppo
    r = runner.invoke(app, ["export-policy", ckpt, "--format", "torchscript", "--out", str(tmp_path / "p.pt")])
    assert r.exit_code == 0, r.output
    assert "without a safety stop" in r.stdout
    module = torch.jit.load(str(tmp_path / "p.pt"))
    info = json.loads((tmp_path / "p.pt.json").read_text())
    assert {k: v["shape"] for k, v in info["inputs"].items()} == {
        "last_action": ["batch", 2], "lidar": ["batch", 16], "map": ["batch", 2, 8, 8], "searched": ["batch", 2, 8, 8],
        "time": ["batch", 1]}
    assert info["output"]["shape"] == ["batch", 2] and info["safety_stop"] is False
    from toolkit.gym_env import SearchVectorEnv
    from toolkit.rl.method import PPOPolicy
    from toolkit.worldgen.bank import WorldBank

    env = SearchVectorEnv(WorldBank.load(proc, names=["easy_a"]), SIM, num_envs=3, seed=0)
    policy = PPOPolicy(env.sim, ckpt)
    obs, _ = env.reset()
    for _ in range(5):
        expected = policy.act(env.sim.obs, env.sim)
        with torch.no_grad():
            action = module(*(torch.from_numpy(obs[k]) for k in info["inputs"])).numpy()
        assert np.abs(action - expected).max() <= 1e-5
        obs, *_ = env.step(action)
    r = runner.invoke(app, ["export-policy", ckpt, "--out", str(tmp_path / "p.onnx")])
    assert r.exit_code == 0, r.output
    import onnx

    model = onnx.load(str(tmp_path / "p.onnx"))
    onnx.checker.check_model(model)
    assert [i.name for i in model.graph.input] == ["last_action", "lidar", "map", "searched", "time"]
    assert "Gymnasium env autosearch/Search-v0" in model.doc_string and "(v m/s, w rad/s)" in model.doc_string
    assert json.loads(model.metadata_props[0].value)["sim_config"]["lidar_beams"] == 16


def test_resume_continues_the_run(trained, tmp_path):
    import shutil

    _, run = trained
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    before = len(read_run(copy))
    r = runner.invoke(app, ["train", "--resume", str(copy), "--iterations", "6", "--threads", "1",
                            "--torch-threads", "1"])
    assert r.exit_code == 0, r.output
    after = read_run(copy)
    # the envs restart (staggered again: those first episodes are not rows), then full
    # 20-step episodes end from the 4th iteration (index 3) on
    assert after.manifest["iterations"] == 6 and len(after) > before
    assert after.columns["episode"].tolist() == list(range(len(after)))
    assert after.columns["iteration"].max() >= 3
    # TensorBoard: every iteration once, the one resumed from kept; rsl-rl's names there too
    scalars = tensorboard_scalars(copy)
    assert scalars["Loss/learning_rate"] == [1, 2, 3, 4, 5, 6]
    for tag in ("Train/mean_reward", "Train/mean_episode_length", "Policy/mean_std", "Perf/total_fps"):
        assert tag in scalars, tag
    assert scalars["Policy/mean_std"] == [1, 2, 3, 4, 5, 6]


def tensorboard_scalars(run) -> dict:
    """Tag -> steps of the run's TensorBoard scalars, as TensorBoard reads them."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    ea = EventAccumulator(str(run / "tb"))
    ea.Reload()
    return {tag: [e.step for e in ea.Scalars(tag)] for tag in ea.Tags()["scalars"]}


def test_resume_from_an_older_checkpoint_drops_the_later_events(trained, tmp_path):
    # as a run killed after logging iteration 2 but before checkpointing it
    _, run = trained
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    shutil.copy(copy / "checkpoints" / "model_000001.pt", copy / "checkpoints" / "latest.pt")
    r = runner.invoke(app, ["train", "--resume", str(copy), "--iterations", "3", "--threads", "1",
                            "--torch-threads", "1"])
    assert r.exit_code == 0, r.output
    assert tensorboard_scalars(copy)["Loss/learning_rate"] == [1, 2, 3]


def test_a_checkpoint_written_before_the_rsl_rl_names_works_everywhere(trained, banks, tmp_path):
    from tests.rl.test_checkpoint import as_version_1
    from toolkit.rl.checkpoint import load_checkpoint

    _, run = trained
    proc, _ = banks
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    as_version_1(load_checkpoint(copy / "checkpoints" / "latest.pt"), copy / "checkpoints" / "latest.pt")
    assert torch.load(copy / "checkpoints" / "latest.pt", weights_only=True)["iteration"] == 2
    r = runner.invoke(app, ["eval", "--method", "ppo", "--checkpoint", str(copy), "--worlds", str(proc), "--world",
                            "easy_a", "--episodes", "2", "--envs", "2", "--out", str(tmp_path / "ev")])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["export-policy", str(copy), "--out", str(tmp_path / "p.onnx")])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["train", "--resume", str(copy), "--iterations", "3", "--threads", "1",
                            "--torch-threads", "1"])
    assert r.exit_code == 0, r.output
    assert "finished: 3 iterations" in r.stdout and load_checkpoint(copy)["iter"] == 3


def test_bad_options(trained, banks, tmp_path):
    config, run = trained
    proc, _ = banks
    one_line_error(runner.invoke(app, ["train", "--config", str(config), "--out", str(run)]), "already exists")
    one_line_error(runner.invoke(app, ["train", "--resume", str(run), "--config", str(config)]),
                   "--resume takes the run's own settings")
    one_line_error(runner.invoke(app, ["train", "--config", str(config), "--out", str(tmp_path / "g"),
                                       "--device", "cuda"]), "no CUDA GPU")
    one_line_error(runner.invoke(app, ["train", "--config", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "x")]),
                   "not found")
    (tmp_path / "bad.yaml").write_text("envs: many\n")
    one_line_error(runner.invoke(app, ["train", "--config", str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "x")]),
                   "envs must be an integer")
    one_line_error(runner.invoke(app, ["eval", "--method", "ppo", "--worlds", str(proc), "--out", str(tmp_path / "e")]),
                   "needs --checkpoint")
    one_line_error(runner.invoke(app, ["eval", "--method", "ppo", "--checkpoint", str(run), "--worlds", str(proc),
                                       "--max-steps", "99", "--out", str(tmp_path / "e")]),
                   "max_steps=20 (checkpoint) vs 99 (here)")
    one_line_error(runner.invoke(app, ["train", "--resume", str(tmp_path)]), "is not a run folder")
    # a config whose world bank is missing (a relative path run from another folder) left
    # an empty run folder behind
    (tmp_path / "nobank.yaml").write_text(yaml.safe_dump({**yaml.safe_load(config.read_text()),
                                                          "worlds": str(tmp_path / "missing.h5")}))
    one_line_error(runner.invoke(app, ["train", "--config", str(tmp_path / "nobank.yaml"), "--out",
                                       str(tmp_path / "nb")]), "not found")
    assert not (tmp_path / "x").exists() and not (tmp_path / "e").exists() and not (tmp_path / "g").exists()
    assert not (tmp_path / "nb").exists()


def train_and_evaluate(config, proc, tmp_path, **changes):
    """One iteration of the tiny config with ``changes``, then 3 episodes of
    ``eval --method ppo`` of the run; returns the run folder."""
    (tmp_path / "variant.yaml").write_text(yaml.safe_dump({**yaml.safe_load(config.read_text()), "iterations": 1,
                                                           **changes}))
    run = tmp_path / "run"
    r = runner.invoke(app, ["train", "--config", str(tmp_path / "variant.yaml"), "--out", str(run), "--threads", "1",
                            "--torch-threads", "1"])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["eval", "--method", "ppo", "--checkpoint", str(run), "--worlds", str(proc), "--world",
                            "easy_a", "--episodes", "3", "--envs", "2", "--out", str(tmp_path / "ev")])
    assert r.exit_code == 0, r.output
    assert len(read_run(tmp_path / "ev")) == 3
    return run


def test_a_recurrent_policy_trains_evaluates_and_exports(trained, banks, tmp_path):
    config, _ = trained
    proc, _ = banks
    run = train_and_evaluate(config, proc, tmp_path, model={"rnn": "gru", "rnn_hidden_dim": 8})
    # a new episode begins with an empty memory: env 1, begun again, acts as at its first step
    from toolkit.rl.method import PPOPolicy
    from toolkit.sim.batch import BatchSim
    from toolkit.worldgen.bank import WorldBank

    sim = BatchSim(WorldBank.load(proc), SIM, num_envs=2, seed=0)
    obs = sim.reset()
    policy = PPOPolicy(sim, str(run))
    first = policy.act(obs, sim).copy()
    for _ in range(3):
        later = policy.act(obs, sim).copy()
    policy.begin_episodes(np.array([1]), np.zeros(1, np.uint64))
    again = policy.act(obs, sim)
    assert not np.allclose(later[0], first[0], atol=1e-4)  # the memory changed the action
    assert np.allclose(again[1], first[1], atol=1e-6)
    assert not np.allclose(again[0], first[0], atol=1e-4)  # env 0 keeps its memory
    # export: memory in, memory out
    r = runner.invoke(app, ["export-policy", str(run), "--format", "torchscript", "--out", str(tmp_path / "p.pt")])
    assert r.exit_code == 0, r.output
    assert "(memory: zeros at an episode's start)" in r.output
    info = json.loads((tmp_path / "p.pt.json").read_text())
    assert info["memory"] == [1, "batch", 8]
    module = torch.jit.load(str(tmp_path / "p.pt"))
    action, memory = module(*gym_observation(3), torch.zeros(1, 3, 8))
    assert action.shape == (3, 2) and memory.shape == (1, 3, 8) and memory.abs().sum() > 0
    r = runner.invoke(app, ["export-policy", str(run), "--out", str(tmp_path / "p.onnx")])
    assert r.exit_code == 0, r.output
    import onnx

    graph = onnx.load(str(tmp_path / "p.onnx")).graph
    assert [i.name for i in graph.input] == ["last_action", "lidar", "map", "searched", "time", "memory"]
    assert [o.name for o in graph.output] == ["action", "memory_out"]


def gym_observation(n: int) -> tuple[torch.Tensor, ...]:
    """``n`` observations of the tiny SIM as the Gymnasium env gives them (after reset)."""
    from toolkit.gym_env import SearchVectorEnv
    from tests.rl.conftest import room

    obs, _ = SearchVectorEnv([room("a")], SIM, num_envs=n).reset()
    return tuple(torch.from_numpy(obs[k]) for k in ("last_action", "lidar", "map", "searched", "time"))


def test_a_guided_policy_trains_evaluates_and_exports(trained, banks, tmp_path):
    config, plain = trained
    proc, _ = banks
    run = train_and_evaluate(config, proc, tmp_path, guide={"method": "camera-frontier"})
    assert yaml.safe_load((run / "config.yaml").read_text())["guide"]["method"] == "camera-frontier"
    from toolkit.rl.method import PPOPolicy
    from toolkit.sim.batch import BatchSim
    from toolkit.worldgen.bank import WorldBank

    sim = BatchSim(WorldBank.load(proc), SIM, num_envs=2, seed=0)
    obs = sim.reset()
    policy = PPOPolicy(sim, str(run))
    policy.begin_episodes(np.arange(2), np.zeros(2, np.uint64))
    policy.act(obs, sim)
    assert policy._obs["state"].shape == (2, 7) and (policy._obs["state"][:, 6] == 1).all()
    assert len(policy.overlays(0, sim)[1].xy) == 1  # the guide's goal is drawn
    assert PPOPolicy(sim, str(plain)).guide is None  # trained without one
    r = runner.invoke(app, ["export-policy", str(run), "--format", "torchscript", "--out", str(tmp_path / "p.pt")])
    assert r.exit_code == 0, r.output
    info = json.loads((tmp_path / "p.pt.json").read_text())
    assert info["inputs"]["guide"]["shape"] == ["batch", 4] and info["guide"]["method"] == "camera-frontier"
    module = torch.jit.load(str(tmp_path / "p.pt"))
    assert module(*gym_observation(2), torch.rand(2, 4)).shape == (2, 2)
    # trained before the guide's clearance existed: with the planners' 0.02, in eval and on resume
    from toolkit.rl.checkpoint import load_checkpoint
    from toolkit.rl.method import checkpoint_guide
    from toolkit.rl.run import resume_config

    assert checkpoint_guide(load_checkpoint(str(run / "checkpoints" / "latest.pt"))).clearance == 0.3
    old = tmp_path / "old-run"
    shutil.copytree(run, old)
    ckpt = load_checkpoint(str(old / "checkpoints" / "latest.pt"))
    del ckpt["config"]["guide"]["clearance"]
    torch.save(ckpt, old / "checkpoints" / "latest.pt")
    manifest = json.loads((old / "manifest.json").read_text())  # written then too, without the setting
    del manifest["config"]["guide"]["clearance"]
    (old / "manifest.json").write_text(json.dumps(manifest))
    assert checkpoint_guide(ckpt).clearance == 0.02
    assert resume_config(old)[0].guide == GuideConfig(method="camera-frontier", clearance=0.02)


def test_a_checkpoint_from_before_guides_loads_without_one(trained, tmp_path):
    from toolkit.rl.checkpoint import load_checkpoint
    from toolkit.rl.method import checkpoint_guide

    _, run = trained
    ckpt = load_checkpoint(str(run / "checkpoints" / "latest.pt"))
    del ckpt["config"]["guide"]
    assert not checkpoint_guide(ckpt).enabled
