"""Checkpoints: round trip, resume determinism, and one-line refusals of bad files."""

import contextlib
import dataclasses
import io

import pytest
import torch

from tests.rl.conftest import tiny_config
from toolkit.errors import AutosearchError
from toolkit.rl.checkpoint import load_checkpoint, save_checkpoint
from toolkit.rl.config import POLICY_SIM, ModelConfig
from toolkit.rl.method import check_spec
from toolkit.rl.trainer import Trainer


def quiet_trainer(*args, **kw):
    with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the models
        return Trainer(*args, **kw)


def params(trainer):
    """Every parameter of a Trainer's (or an rsl-rl runner's) actor and critic, joined."""
    return torch.cat([p.detach().flatten() for p in list(trainer.alg.actor.parameters())
                      + list(trainer.alg.critic.parameters())])


def trained(banks, tmp_path, iterations: int):
    """A Trainer after ``iterations`` iterations in run folder tmp_path/run."""
    run = tmp_path / "run"
    run.mkdir()
    t = quiet_trainer(tiny_config(banks, iterations=3), run)
    t.train(iterations)
    return t, run


@pytest.mark.parametrize("model", [ModelConfig(), ModelConfig(rnn="gru", rnn_hidden_dim=16),
                                   ModelConfig(rnn="gru", rnn_hidden_dim=16, critic_rnn=False)],
                         ids=["feed-forward", "recurrent", "recurrent-actor"])
def test_round_trip_and_resume_twice_gives_identical_parameters(banks, tmp_path, model):
    cfg = tiny_config(banks, iterations=3, model=model)
    run = tmp_path / "run"
    run.mkdir()
    t = quiet_trainer(cfg, run)
    t.train(1)
    ckpt = load_checkpoint(run / "checkpoints" / "latest.pt")
    assert ckpt["iter"] == 1 and ckpt["infos"]["env_steps"] == 8 * 8
    assert torch.equal(ckpt["actor_state_dict"]["mlp.0.weight"], t.alg.actor.state_dict()["mlp.0.weight"])
    resumed = []
    for _ in range(2):
        r = quiet_trainer(cfg, None, resume=ckpt, log=False)
        assert r.iteration == 1 and torch.equal(params(r), params(t))  # parameters restored
        assert r.curriculum.level.tolist() == t.curriculum.level.tolist()
        for _ in range(2):
            r.run_iteration()
        resumed.append(params(r))
    assert torch.equal(resumed[0], resumed[1])
    assert not torch.equal(resumed[0], params(t))  # and they did learn


def bad_files(tmp_path):
    good = tmp_path / "good.pt"
    torch.save({"format": "autosearch.checkpoint", "format_version": 1, "config": {}, "rsl_rl": {}, "obs_shapes": {},
                "actor_state_dict": {}}, good)
    data = good.read_bytes()
    (tmp_path / "truncated.pt").write_bytes(data[: len(data) // 2])
    (tmp_path / "text.pt").write_text("not a checkpoint")
    torch.save({"actor_state_dict": {}, "iter": 3}, tmp_path / "rsl_rl.pt")  # a plain rsl-rl file
    torch.save({"format": "autosearch.checkpoint", "format_version": 9}, tmp_path / "future.pt")
    # a whole pickled model (a Python object): never unpickled
    torch.save({"format": "autosearch.checkpoint", "model": torch.nn.Linear(2, 2)}, tmp_path / "pickled.pt")
    torch.save({"format": "autosearch.checkpoint", "format_version": 1}, tmp_path / "partial.pt")


@pytest.mark.parametrize("name, message", [
    ("missing.pt", "not found"),
    ("truncated.pt", "not a readable checkpoint"),
    ("text.pt", "not a readable checkpoint"),
    ("rsl_rl.pt", "not an autosearch checkpoint"),
    ("future.pt", "version 9"),
    ("pickled.pt", "does not unpickle"),
    ("partial.pt", "has no 'config'"),
])
def test_bad_checkpoints_are_refused_in_one_line(tmp_path, name, message):
    bad_files(tmp_path)
    with pytest.raises(AutosearchError, match=message):
        load_checkpoint(tmp_path / name)


def test_a_checkpoint_of_another_shape_names_what_differs(banks, tmp_path):
    cfg = tiny_config(banks)
    t = quiet_trainer(cfg, None, log=False)
    save_checkpoint(tmp_path / "a.pt", t.payload())
    other = quiet_trainer(tiny_config(banks, model=ModelConfig(hidden_dims=(32, 16))), None, log=False)
    with pytest.raises(AutosearchError, match=r"the actor does not fit this model \(shapes mlp.0.weight"):
        other.load_weights(load_checkpoint(tmp_path / "a.pt"))
    with pytest.raises(AutosearchError, match="without checkpoints/latest.pt"):
        load_checkpoint(tmp_path)


def test_a_checkpoint_from_before_pooled_crops_counts_as_point_sampled():
    # Checkpoints saved before SimConfig.crop_pooling existed lack the key: they were
    # trained on point-sampled crops, so they match crop_pooling false and no other.
    saved = {k: v for k, v in POLICY_SIM.to_dict().items() if k != "crop_pooling"}
    ckpt = {"config": {"sim": saved}, "path": "old.pt"}
    check_spec(ckpt, POLICY_SIM)
    with pytest.raises(AutosearchError, match=r"crop_pooling=False \(checkpoint\) vs True \(here\)"):
        check_spec(ckpt, dataclasses.replace(POLICY_SIM, crop_pooling=True))


def as_version_1(ckpt: dict, path) -> None:
    """Save ``ckpt`` as checkpoints were written before the rsl-rl names: ``iteration``
    and the counters at the top."""
    old = {k: v for k, v in ckpt.items() if k not in ("iter", "infos", "path")}
    torch.save({**old, "format_version": 1, "iteration": ckpt["iter"], **ckpt["infos"]}, path)


def test_rsl_rl_loads_our_checkpoint_and_learns_on(banks, tmp_path):
    import copy

    from rsl_rl.runners import OnPolicyRunner

    from toolkit.rl.env import SearchVecEnv
    from toolkit.sim.batch import BatchSim
    from toolkit.sim.config import SimConfig
    from toolkit.worldgen.bank import WorldBank

    t, run = trained(banks, tmp_path, 2)
    path = run / "checkpoints" / "latest.pt"
    saved = load_checkpoint(path)
    # a runner built from the saved config, as an rsl-rl user builds one
    sim = BatchSim(WorldBank.load(saved["config"]["worlds"]), SimConfig.from_dict(saved["config"]["sim"]), num_envs=4)
    with contextlib.redirect_stdout(io.StringIO()):
        runner = OnPolicyRunner(SearchVecEnv(sim), copy.deepcopy(saved["rsl_rl"]), log_dir=None)
        infos = runner.load(str(path))
    assert runner.current_learning_iteration == 2
    assert infos == {"env_steps": 2 * 8 * 8, "episodes": t.episodes, "wall_s": pytest.approx(t.wall_s)}
    assert torch.equal(params(runner), params(t))
    assert runner.alg.learning_rate == pytest.approx(t.alg.learning_rate)
    with contextlib.redirect_stdout(io.StringIO()):
        runner.learn(1)  # rsl-rl's convention: one more
    assert runner.current_learning_iteration == 2 and not torch.equal(params(runner), params(t))


def test_a_version_1_checkpoint_still_resumes(banks, tmp_path):
    t, run = trained(banks, tmp_path, 1)
    as_version_1(load_checkpoint(run / "checkpoints" / "latest.pt"), tmp_path / "v1.pt")
    old = load_checkpoint(tmp_path / "v1.pt")
    assert old["iter"] == 1 and old["infos"] == {"env_steps": 64, "episodes": t.episodes, "wall_s": t.wall_s}
    r = quiet_trainer(t.cfg, None, resume=old, log=False)
    assert (r.iteration, r.env_steps, r.episodes) == (1, 64, t.episodes) and torch.equal(params(r), params(t))
