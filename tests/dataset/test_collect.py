"""Collection: each episode equals a hand-driven reference run, N + 1 observations
with the final one kept, the episodes do not depend on --envs, the CLI command, and a
collecting process killed mid-run keeps every finished episode."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from cli import app
from tests.conftest import REPO
from tests.dataset.conftest import SIM, collect_to
from tests.dataset.helpers import assert_episode_equal, read_all
from tests.test_cli_worlds import one_line_error
from toolkit.dataset import schema
from toolkit.dataset.config import CollectConfig, build_collect_config
from toolkit.rollout.config import parse_shard
from toolkit.dataset.export import export_d4rl
from toolkit.dataset.reader import RolloutReader
from toolkit.dataset.validate import validate
from toolkit.errors import AutosearchError
from toolkit.methods import build_policy
from toolkit.rollout.config import RolloutConfig
from toolkit.sim import observation
from toolkit.sim.batch import BatchSim
from toolkit.sim.rng import POLICY_STREAM, SIM_STREAM, episode_states
from toolkit.worldgen.bank import WorldBank

runner = CliRunner()


def reference_episode(bank, j, method, seed, alpha_range, sim_config=SIM):
    """Episode j by hand: one env on world j mod W with the sim and policy streams j of
    ``seed``, until done."""
    sim = BatchSim(bank, sim_config, num_envs=1, world_ids=[j % len(bank)], autoreset=False)
    levels = observation.crop_levels(sim_config.crop_pooling)
    sim.rng[0] = episode_states(seed, [j], SIM_STREAM)[0]
    policy = build_policy(sim, RolloutConfig(method=method, alpha_range=alpha_range))
    obs = sim.reset()
    policy.begin_episodes(np.array([0]), episode_states(seed, [j], POLICY_STREAM))
    rows = [observation.encode(obs, levels=levels)]
    poses, actions, rewards, term, trunc = [sim.pose[0].astype(np.float32)], [], [], [], []
    done = False
    while not done:
        a = np.array(policy.act(obs, sim), np.float64)
        obs, r, te, tr, info = sim.step(a)
        actions.append(np.clip(a[0], [SIM.v_min, -SIM.w_max], [SIM.v_max, SIM.w_max]).astype(np.float32))
        rewards.append(r[0])
        term.append(te[0])
        trunc.append(tr[0])
        rows.append(observation.encode(obs, levels=levels))
        poses.append(sim.pose[0].astype(np.float32))
        done = bool(info["done"][0])
    alpha = float(policy.episode_info(np.array([0]))["alpha"][0])
    obs_rows = {k: np.concatenate([r[k] for r in rows]) for k in rows[0]}
    return obs_rows, np.array(actions), np.array(rewards, np.float32), np.array(term), np.array(trunc), \
        np.array(poses), alpha, sim


def test_episodes_equal_reference_runs(cfe_dataset, bank_file):
    bank = WorldBank.load(bank_file)
    with RolloutReader(cfe_dataset) as r:
        assert len(r) == 6
        for k in range(len(r)):
            ep = r.episode(k)
            j = ep.attrs["episode_index"]
            assert j == k  # consolidated in run order
            obs, actions, rewards, term, trunc, poses, alpha, sim = reference_episode(
                bank, j, "camera-frontier", 3, (0.25, 0.75))
            n = len(ep)
            assert n == len(actions) and all(v.shape[0] == n + 1 for v in ep.observations.values())
            for key in obs:  # N + 1 observations, the final one included
                assert np.array_equal(ep.observations[key], obs[key]), key
            assert np.array_equal(ep.actions, actions)
            assert np.array_equal(ep.rewards, rewards)
            assert np.array_equal(ep.terminations, term) and np.array_equal(ep.truncations, trunc)
            assert np.array_equal(ep.infos["pose"], poses)
            assert ep.attrs["world"] == bank[j % 2].name and np.all(ep.infos["world"] == j % 2)
            assert ep.attrs["alpha"] == alpha and 0.25 <= alpha <= 0.75
            assert np.all(ep.infos["alpha"] == np.float32(alpha))
            cell = bank[j % 2].resolution ** 2
            assert ep.infos["searched_m2"][-1] == pytest.approx(sim.searched_cells[0] * cell)
            assert ep.attrs["searched_m2"] == pytest.approx(float(ep.infos["searched_m2"][-1]))
            assert ep.infos["coverage"][-1] == pytest.approx(ep.attrs["coverage"], rel=1e-6)
            assert np.all(np.diff(ep.infos["searched_m2"]) >= 0)
            assert ep.attrs["search_speed"] == pytest.approx(ep.attrs["searched_m2"] / (n * SIM.dt))
            assert ep.attrs["seed"] == 3 and ep.attrs["method"] == "camera-frontier"


def test_pooled_crops_are_stored_as_shares(tmp_path, bank_file):
    # With crop_pooling the 1 m searched crop (scale 2 of 0.5 m cells) holds shares of
    # 2 x 2 blocks, stored as share x 200: the codes equal the hand-run episode's, the
    # space declares high 200 (the map's codes stay 0..2), and the dataset validates.
    cfg = dataclasses.replace(SIM, crop_pooling=True)
    collect_to(tmp_path / "pooled-v0", bank_file, sim=cfg, episodes=2, envs=2)
    bank = WorldBank.load(bank_file)
    with RolloutReader(tmp_path / "pooled-v0") as r:
        assert np.max(r.observation_space["subspaces"]["searched"]["high"]) == 200
        assert np.max(r.observation_space["subspaces"]["map"]["high"]) == 2
        for k in range(2):
            ep = r.episode(k)
            obs = reference_episode(bank, ep.attrs["episode_index"], "camera-frontier", 3, (0.25, 0.75), cfg)[0]
            for key in obs:
                assert np.array_equal(ep.observations[key], obs[key]), key
            coarse = ep.observations["searched"][:, 1]
            assert np.isin(coarse, (50, 100, 150)).any()  # 1, 2 or 3 of a block's 4 cells searched
            assert set(np.unique(ep.observations["searched"][:, 0])) <= {0, 200}  # fine crop: single cells
    assert validate(tmp_path / "pooled-v0").ok
    # Read back as the simulator's values: code / 200, through the batches and the flat
    # export (episode 0 first: 20 steps, observations of 2 + 16 + 288 columns before
    # the searched crops).
    with RolloutReader(tmp_path / "pooled-v0") as r:
        want = r.episode(0).observations["searched"][:20] / np.float32(200)
        batch = next(r.iter_batches(batch_size=20, shuffle=False, fields=("observations",)))
    assert np.array_equal(batch["observations"]["searched"], want)
    export_d4rl(tmp_path / "pooled-v0", tmp_path / "flat.h5")
    with h5py.File(tmp_path / "flat.h5") as fh:
        assert np.array_equal(fh["observations"][:20, 306:594].reshape(want.shape), want)


def test_envs_do_not_change_the_episodes(cfe_dataset, bank_file, tmp_path):
    collect_to(tmp_path / "one-env-v0", bank_file, envs=1)
    for a, b in zip(read_all(cfe_dataset), read_all(tmp_path / "one-env-v0"), strict=True):
        assert_episode_equal(a, b)


def test_random_policy_collides_and_validates(random_dataset):
    report = validate(random_dataset)
    assert report.ok, report.problems
    eps = read_all(random_dataset)
    assert len(eps) == 8
    collided = [e for e in eps if e.terminations[-1]]
    assert collided, "the corridor world should make random actions collide"
    for e in collided:
        assert e.rewards[-1] == SIM.collision_penalty and not e.truncations.any() and e.attrs["collision"]
    for e in eps:
        assert np.isnan(e.attrs["alpha"]) and np.isnan(e.infos["alpha"]).all()
        assert e.terminations[-1] != e.truncations[-1]


def test_metadata_records_provenance(cfe_dataset, bank_file):
    meta = json.loads((cfe_dataset / "data" / "metadata.json").read_text())
    for key in schema.MINARI_KEYS + schema.OWN_KEYS:
        assert key in meta, key
    assert meta["dataset_id"] == "autosearch/cfe-v0" and meta["minari_version"] == "0.5.0"
    assert meta["jpeg_encoding"] is False and meta["data_format"] == "hdf5"
    assert meta["total_episodes"] == 6 and meta["total_steps"] == sum(len(e) for e in read_all(cfe_dataset))
    assert meta["sim_config"] == SIM.to_dict() and meta["seed"] == 3
    assert meta["policy"]["method"] == "camera-frontier" and meta["policy"]["alpha_range"] == [0.25, 0.75]
    assert meta["policy"]["frontier"]["replan_interval"] == 10
    from toolkit.provenance import file_sha256

    assert meta["world_banks"] == [{"file": str(bank_file), "sha256": file_sha256(bank_file)}]
    assert [w["name"] for w in meta["worlds"]] == ["rooms", "corridor"]
    assert meta["collection"]["complete"] is True and meta["collection"]["episode_indices"] == [0, 6]
    assert "numpy" in meta["packages"] and "description" in meta and "camera-frontier" in meta["description"]
    assert meta["observation_space"] == schema.space_json(schema.observation_space(SIM))


def test_shards_and_config(tmp_path):
    assert parse_shard("1/4") == (1, 4)
    for bad in ("4/4", "x", "1/0", "-1/2"):
        with pytest.raises(AutosearchError, match="shard"):
            parse_shard(bad)
    cfg = CollectConfig(episodes=10, shard=(1, 3))
    assert list(cfg.episode_range) == [3, 4, 5]
    blocks = [list(CollectConfig(episodes=10, shard=(i, 3)).episode_range) for i in range(3)]
    assert sum(blocks, []) == list(range(10))
    with pytest.raises(AutosearchError, match="more shards"):
        CollectConfig(episodes=2, shard=(0, 3))
    paper = build_collect_config("camera-frontier", REPO / "data/configs/paper.yaml", sim_overrides={"max_steps": 50})
    assert paper.alpha_range == (0.25, 0.75) and paper.episodes == 64 and paper.sim.max_steps == 50
    assert paper.world_names == ("urban_circuit_practice_03",)


def test_cli_collect(bank_file, tmp_path):
    out = tmp_path / "cli-v0"
    args = ["collect", "--method", "map-frontier", "--alpha-range", "0", "1", "--worlds", str(bank_file),
            "--world", "rooms", "--episodes", "3", "--envs", "2", "--seed", "1", "--max-steps", "15",
            "--out", str(out), "--threads", "1"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    assert "wrote 3 episodes (45 transitions)" in r.stdout and "B/transition" in r.stdout
    assert "collecting map-frontier" in r.stderr and "3/3" in r.stderr
    with RolloutReader(out) as rd:
        assert len(rd) == 3 and rd.metadata["sim_config"]["max_steps"] == 15
        assert {rd.attrs(k)["world"] for k in range(3)} == {"rooms"}
    one_line_error(runner.invoke(app, args), "already exists")
    assert runner.invoke(app, args + ["--force"]).exit_code == 0
    one_line_error(runner.invoke(app, args[:-2] + ["--shard", "2/2", "--force"]), "give I/M with 0 <= I < M")
    one_line_error(runner.invoke(app, ["collect", "--out", str(tmp_path / "x-v0"), "--method", "teleport"]),
                   "unknown method")
    one_line_error(runner.invoke(app, ["collect", "--out", str(tmp_path / "x-v0"), "--alpha", "0.5", "--alpha-range",
                                       "0", "1"]), "not both")
    one_line_error(runner.invoke(app, ["collect", "--out", str(tmp_path / "x-v0"), "--worlds", str(bank_file),
                                       "--world", "atlantis"]), "'atlantis' not in")
    assert not (tmp_path / "x-v0").exists()
    # a folder without -vN once became id NAME-v0 silently, and broke 'minari list' of its root
    small = ["collect", "--method", "random", "--worlds", str(bank_file), "--episodes", "1", "--envs", "1"]
    one_line_error(runner.invoke(app, small + ["--out", str(tmp_path / "cfe-small")]),
                   "dataset folder 'cfe-small' must be named NAME-vN, e.g. cfe-small-v0")
    one_line_error(runner.invoke(app, small + ["--out", str(tmp_path / "cfe-v0"), "--dataset-id", "lab/cfe-v1"]),
                   "needs its folder named cfe-v1")
    assert not (tmp_path / "cfe-small").exists() and not (tmp_path / "cfe-v0").exists()


def test_cli_collect_counts_episodes_per_world_as_eval_does(bank_file, tmp_path):
    # 2 per world of the bank's two: 4 episodes, every world in them
    out = tmp_path / "per-world-v0"
    r = runner.invoke(app, ["collect", "--method", "random", "--worlds", str(bank_file), "--episodes", "2", "--envs", "2",
                            "--max-steps", "5", "--out", str(out), "--threads", "1"])
    assert r.exit_code == 0 and "wrote 4 episodes" in r.stdout, r.output
    with RolloutReader(out) as rd:
        assert sorted(rd.attrs(k)["world"] for k in range(len(rd))) == ["corridor", "corridor", "rooms", "rooms"]
        assert rd.metadata["collection"]["episodes_planned"] == 4


def _committed(path) -> int:
    try:
        return json.loads((path / "data" / "metadata.json").read_text())["total_episodes"]
    except (OSError, ValueError, KeyError):
        return 0


def test_killed_collection_keeps_every_finished_episode(bank_file, tmp_path):
    """SIGKILL a collecting process once some episodes are on disk; validate what is left."""
    out = tmp_path / "killed-v0"
    code = ("import sys; from cli import app; sys.argv = ['autosearch'] + sys.argv[1:]; app()")
    args = [sys.executable, "-c", code, "collect", "--method", "camera-frontier", "--alpha-range", "0.25", "0.75",
            "--worlds", str(bank_file), "--episodes", "200", "--envs", "2", "--seed", "3", "--max-steps",
            str(SIM.max_steps), "--out", str(out), "--threads", "1"]
    # the same simulator settings as SIM, so the kept episodes can be checked against a clean run
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.Popen(args, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 240
        while _committed(out) < 4 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, proc.stderr.read().decode()[-2000:]
        assert _committed(out) >= 4, "no episodes were committed in time"
        time.sleep(0.3)  # land somewhere in the middle of the next flushes
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    report = validate(out)
    assert report.ok, report.problems
    meta = json.loads((out / "data" / "metadata.json").read_text())
    assert meta["collection"]["complete"] is False
    kept = read_all(out)
    assert len(kept) == report.episodes >= 4
    # the kept episodes are exactly those of an uninterrupted run (same seed and settings)
    indices = [e.attrs["episode_index"] for e in kept]
    assert len(set(indices)) == len(indices) and max(indices) < 400
    from toolkit.dataset.collect import collect
    from toolkit.sim.config import SimConfig

    # episode j does not depend on the run's length: a clean run of len(kept) episodes
    cfg = CollectConfig(method="camera-frontier", alpha_range=(0.25, 0.75), worlds=str(bank_file),
                        episodes=len(kept), envs=3, seed=3, sim=SimConfig(max_steps=SIM.max_steps))
    clean = read_all(collect(cfg, WorldBank.load(bank_file), tmp_path / "clean-v0", argv=[]).path)
    by_index = {e.attrs["episode_index"]: e for e in clean}
    for e in kept:
        assert_episode_equal(e, by_index[e.attrs["episode_index"]])


def test_ctrl_c_writes_the_pending_episodes(bank_file, tmp_path, monkeypatch):
    """With flushes spaced far apart, finished episodes wait in memory; an interrupt
    writes them before it stops the run."""
    import toolkit.dataset.collect as collect_module

    monkeypatch.setattr(collect_module, "FLUSH_SPACING", 1e12)
    real = collect_module.run_episodes

    def interrupting(*args, **kw):
        class Interrupt(collect_module.Observer):
            calls = 0

            def stepped(self, *a):
                Interrupt.calls += 1
                if Interrupt.calls == 50:
                    raise KeyboardInterrupt

        return real(*args, **{**kw, "observers": [*kw["observers"], Interrupt()]})

    monkeypatch.setattr(collect_module, "run_episodes", interrupting)
    with pytest.raises(KeyboardInterrupt):
        collect_to(tmp_path / "c-v0", bank_file, episodes=12, envs=3, sim=SIM.__class__(
            **{**SIM.to_dict(), "random_start": False, "crop_scales": (1, 2)}))
    report = validate(tmp_path / "c-v0")
    assert report.ok and report.episodes == 6  # two rounds of 3: the second only in memory until the interrupt
