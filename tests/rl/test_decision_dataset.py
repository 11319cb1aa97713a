"""Decision datasets (``collect --decisions``): camera frontier's decisions recorded in the
Minari layout equal its step-level episode on the decisions' clock, the validator
holds them to their rules, and a selector's warm start clones them."""

import shutil

import h5py
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from cli import app
from tests.rl.conftest import SIM, tiny_yaml
from tests.test_cli_worlds import one_line_error
from toolkit.dataset.collect import collect
from toolkit.dataset.config import build_collect_config
from toolkit.dataset.reader import RolloutReader
from toolkit.dataset.recorder import EpisodeRecorder, copy_episode
from toolkit.dataset.validate import validate
from toolkit.frontier.decision import CANDIDATE_FEATURES
from toolkit.rl.selector_config import SelectorConfig
from toolkit.rl.selector_method import SelectorPolicy
from toolkit.rollout.driver import Observer, run_episodes
from toolkit.settings import parse_sets

runner = CliRunner()

#: 33 steps at 5 a decision: 7 decisions, the last of 3 steps.
STEPS, INTERVAL, K = 33, 5, 8
SELECTOR = {"method": "camera-frontier", "alpha": 0.25, "candidates": K, "dim": 16, "heads": 2, "layers": 1,
            "interval": INTERVAL}


def decision_config(banks, **extra):
    proc, _ = banks
    overrides = {"worlds": str(proc), "split": "train", "episodes": 2, "envs": 3, "alpha_range": (0.25, 0.25),
                 "decisions": K, **extra}
    sim = {**{k: v for k, v in SIM.to_dict().items() if k in ("lidar_beams", "crop_size", "crop_scales")},
           "max_steps": STEPS, "random_start": True}
    return build_collect_config("camera-frontier", None, overrides, sim, parse_sets([f"decisions.interval={INTERVAL}"]))


@pytest.fixture(scope="module")
def dataset(banks, tmp_path_factory):
    cfg = decision_config(banks)
    out = tmp_path_factory.mktemp("decisions") / "cfe-dec-v0"
    collect(cfg, None, out)
    return cfg, out


class _Keep(Observer):
    """The step-level episodes of a rollout, copied as they end."""

    def __init__(self, recorder):
        self.recorder, self.episodes = recorder, {}

    def finished(self, ends, obs, sim):
        for e in ends:
            self.episodes[e.episode] = copy_episode(self.recorder.episode(e.slot, 0.25, {}))


def test_decisions_are_the_step_level_episode_on_the_decisions_clock(dataset):
    cfg, out = dataset
    assert validate(out).ok, validate(out).problems
    selector = SelectorConfig(method="camera-frontier", alpha=0.25, candidates=K, interval=INTERVAL)
    recorder = EpisodeRecorder()
    keep = _Keep(recorder)
    run_episodes(cfg.load_worlds(), cfg.sim, list(cfg.episode_range), cfg.seed, cfg.envs,
                 make_policy=lambda sim: SelectorPolicy(sim, selector=selector), observers=[recorder, keep])
    best = CANDIDATE_FEATURES.index("best_025")
    with RolloutReader(out) as r:
        assert len(r) == len(keep.episodes) == 2 * 3
        meta = r.metadata
        assert meta["decisions"]["candidates"] == K and meta["decisions"]["alpha"] == 0.25
        assert "env_spec" not in meta and r.action_space == {"type": "Discrete", "dtype": "int64", "start": 0, "n": K}
        for k in range(len(r)):
            dec = r.episode(k)
            ref = keep.episodes[dec.attrs["episode_index"]]
            t = len(ref)
            n = -(-t // INTERVAL)
            assert len(dec) == n
            steps = dec.infos["step"]
            assert steps.tolist() == list(range(0, t, INTERVAL)) + [t]
            for i in range(n):
                assert dec.rewards[i] == pytest.approx(ref.rewards[steps[i]:steps[i + 1]].sum(), rel=1e-5, abs=1e-4)
            np.testing.assert_array_equal(dec.infos["pose"], ref.infos["pose"][steps])
            np.testing.assert_array_equal(dec.infos["searched_m2"], ref.infos["searched_m2"][steps])
            assert dec.terminations[-1] == ref.terminations[-1] and dec.truncations[-1] == ref.truncations[-1]
            assert dec.attrs["searched_m2"] == pytest.approx(float(ref.infos["searched_m2"][-1]))
            choice = dec.infos["planner_choice"]
            np.testing.assert_array_equal(dec.actions, choice[:-1])  # the planner took its own choice
            mask, feats = dec.observations["candidate_mask"], dec.observations["candidates"]
            rows = np.arange(n + 1)
            assert (mask[rows, choice] == 1).all() and (mask.sum(1) >= 1).all()
            real = rows[mask.sum(1) > 1]  # not the placeholder
            assert (feats[real, choice[real], best] == 1).all()  # its choice is its best at its alpha


def test_the_validator_holds_a_decision_dataset_to_its_rules(dataset, tmp_path):
    _, out = dataset
    bad = tmp_path / "bad-v0"
    shutil.copytree(out, bad)
    main = bad / "data" / "main_data.hdf5"
    with h5py.File(main, "r") as fh:
        masks = [fh[f"episode_{k}/observations/candidate_mask"][:-1] for k in range(6)]
    k, row = next((k, int(np.flatnonzero(m.sum(1) < K)[0])) for k, m in enumerate(masks) if (m.sum(1) < K).any())
    pad = int(np.flatnonzero(masks[k][row] == 0)[0])
    with h5py.File(main, "r+") as fh:
        fh[f"episode_{k}/actions"][row] = pad
        fh["episode_0/infos/step"][1] = 7
    problems = validate(bad).problems
    assert any(f"episode_{k}/actions: row {row} chooses candidate {pad}" in p and "padding" in p for p in problems)
    assert any("episode_0/infos/step must count 0, 5, 10" in p for p in problems)


def _set_metadata(folder, **changes):
    import json

    meta_file = folder / "data" / "metadata.json"
    meta = json.loads(meta_file.read_text())
    for key, value in changes.items():
        if isinstance(value, dict):
            meta[key] = {**meta[key], **value}
        else:
            meta[key] = value
    meta_file.write_text(json.dumps(meta))


def test_broken_decision_datasets_are_problem_lines_not_tracebacks(dataset, tmp_path):
    _, out = dataset
    floats = tmp_path / "floats-v0"
    shutil.copytree(out, floats)
    with h5py.File(floats / "data" / "main_data.hdf5", "r+") as fh:
        actions = fh["episode_0/actions"][()]
        del fh["episode_0/actions"]
        fh["episode_0/actions"] = actions.astype(np.float64)
    problems = validate(floats).problems
    assert problems == ["episode_0/actions has dtype float64, must be int64"]
    text = tmp_path / "text-v0"
    shutil.copytree(out, text)
    _set_metadata(text, decisions={"interval": "5"})
    problems = validate(text).problems
    assert problems == ["metadata decisions needs candidates and interval >= 1, got 8 and '5'"]
    r = runner.invoke(app, ["dataset", "info", str(text)])
    one_line_error(r, "metadata decisions needs candidates and interval >= 1")
    gone = tmp_path / "gone-v0"
    shutil.copytree(out, gone)
    _set_metadata(gone, decisions=None)
    assert validate(gone).problems == ["metadata decisions must be an object (the selector's settings and feature names)"]


def test_a_decision_episode_may_end_on_a_decision_step_and_exports_its_own_steps(banks, tmp_path):
    import dataclasses

    from toolkit.dataset.export import export_d4rl

    cfg = decision_config(banks)
    cfg = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, max_steps=30), episodes=3)
    out = tmp_path / "even-v0"
    collect(cfg, None, out)
    assert validate(out).ok, validate(out).problems
    with RolloutReader(out) as r:
        steps = [r.episode(k).infos["step"].tolist() for k in range(len(r))]
    assert steps[0] == [0, 5, 10, 15, 20, 25, 30]  # the time limit falls on a decision: no empty decision
    export_d4rl(out, tmp_path / "flat.h5")
    with h5py.File(tmp_path / "flat.h5") as fh:
        assert fh["infos/step"][:6].tolist() == steps[0][:6]  # the simulator's steps, not the row's


@pytest.mark.parametrize("args, words", [
    (["--method", "random", "--decisions", "8"], "--decisions records the decisions of camera-frontier"),
    (["--method", "camera-frontier", "--alpha", "0.5", "--decisions", "0"], "--decisions 0: give the most"),
    (["--method", "camera-frontier", "--alpha", "0.5", "--decisions", "8", "--set", "decisions=3"],
     "settings: 'decisions' must be a mapping of decision settings"),
    (["--method", "camera-frontier", "--alpha-range", "0.25", "0.75", "--decisions", "8"], "give --alpha A"),
    (["--method", "camera-frontier", "--alpha", "0.5", "--expert", "map-frontier", "--decisions", "8"],
     "leave --expert and --guide out"),
])
def test_collections_of_decisions_they_cannot_record_are_one_line(banks, tmp_path, args, words):
    out = tmp_path / "d-v0"
    r = runner.invoke(app, ["collect", "--worlds", str(banks[0]), "--episodes", "1", *args, "--out", str(out)])
    one_line_error(r, words)
    assert not out.exists()


def _selector_yaml(banks, path, **sim):
    config = tiny_yaml(banks, path)
    data = yaml.safe_load(config.read_text())
    data["sim"].update(max_steps=STEPS, **sim)
    data.update(selector=SELECTOR, warm_start={"epochs": 30, "batch_size": 16, "learning_rate": 0.003})
    data["ppo"] = {"num_steps_per_env": 4, "num_mini_batches": 2}
    config.write_text(yaml.safe_dump(data))
    return config


def test_a_selector_clones_a_decision_dataset_then_collects_its_own(dataset, banks, tmp_path):
    _, out = dataset
    config = _selector_yaml(banks, tmp_path / "sel.yaml")
    run = tmp_path / "run"
    r = runner.invoke(app, ["train", "--config", str(config), "--warm-start", str(out), "--iterations", "1",
                            "--out", str(run), "--threads", "1", "--torch-threads", "1"])
    assert r.exit_code == 0, r.output
    with RolloutReader(out) as reader:
        total = sum(len(e) for e in reader.episodes())
    line = next(l for l in r.stdout.splitlines() if l.startswith("warm start:"))
    assert f"warm start: {total} decisions" in line
    agreement = float(line.split("agreement with the planner ")[1].rstrip("%")) / 100
    assert agreement >= 0.9  # 30 passes over 42 decisions
    own = tmp_path / "own-v0"
    r = runner.invoke(app, ["collect", "--method", "ppo-frontier", "--checkpoint", str(run), "--worlds", str(banks[0]),
                            "--split", "train", "--episodes", "1", "--envs", "3", "--max-steps", str(STEPS),
                            "--beams", str(SIM.lidar_beams), "--decisions", str(K), "--set",
                            f"decisions.interval={INTERVAL}", "--threads", "1", "--out", str(own)])
    assert r.exit_code == 0, r.output
    assert validate(own).ok
    with RolloutReader(own) as reader:
        assert reader.metadata["decisions"]["method"] == "ppo-frontier" and len(reader) == 3
    r = runner.invoke(app, ["collect", "--method", "ppo-frontier", "--checkpoint", str(run), "--worlds", str(banks[0]),
                            "--episodes", "1", "--max-steps", str(STEPS), "--beams", str(SIM.lidar_beams),
                            "--decisions", "4", "--out", str(tmp_path / "k4-v0")])
    one_line_error(r, "use --decisions 8")
    assert not (tmp_path / "k4-v0").exists()


def test_the_clones_critic_learns_each_episodes_discounted_return(dataset):
    from toolkit.rl.selector_bc import load_decisions

    _, out = dataset
    obs, targets, returns = load_decisions([out], gamma=0.5, reward_scale=0.1)
    with RolloutReader(out) as reader:
        first = reader.episode(0)
    n = len(first)
    r = first.rewards.astype(np.float64) * 0.1
    want = [sum(r[j] * 0.5 ** (j - i) for j in range(i, n)) for i in range(n)]
    np.testing.assert_allclose(returns[:n].numpy(), want, rtol=1e-6)
    np.testing.assert_array_equal(targets[:n].numpy(), first.infos["planner_choice"][:n])
    np.testing.assert_array_equal(obs["candidates"][:n].numpy(), first.observations["candidates"][:n])


@pytest.mark.parametrize("which, words", [
    ("steps", "holds steps, not decisions"),
    ("other-k", "is not the selector's decisions (candidates 8 (dataset) vs 6"),
    ("end-to-end", "holds a planner's decisions"),
])
def test_warm_starts_from_the_wrong_dataset_are_one_line(dataset, banks, tmp_path, which, words):
    _, out = dataset
    config = _selector_yaml(banks, tmp_path / "sel.yaml")
    data = yaml.safe_load(config.read_text())
    warm = out
    if which == "steps":
        warm = tmp_path / "steps-v0"
        r = runner.invoke(app, ["collect", "--worlds", str(banks[0]), "--episodes", "1", "--max-steps", "5",
                                "--out", str(warm)])
        assert r.exit_code == 0, r.output
    elif which == "other-k":
        data["selector"]["candidates"] = 6
    else:
        del data["selector"]
    config.write_text(yaml.safe_dump(data))
    r = runner.invoke(app, ["train", "--config", str(config), "--warm-start", str(warm), "--out", str(tmp_path / "run")])
    one_line_error(r, words)
    assert not (tmp_path / "run").exists()


def test_minari_loads_a_decision_dataset(dataset, tmp_path, monkeypatch):
    minari = pytest.importorskip("minari")
    _, out = dataset
    root = tmp_path / "minari"
    (root / "autosearch").mkdir(parents=True)
    shutil.copytree(out, root / "autosearch" / "cfe-dec-v0")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    ds = minari.load_dataset("autosearch/cfe-dec-v0")
    assert ds.action_space.n == K and ds.observation_space["candidates"].shape == (K, len(CANDIDATE_FEATURES))
    with RolloutReader(out) as r:
        assert ds.total_episodes == len(r) and ds.total_steps == sum(len(e) for e in r.episodes())
        for theirs, mine in zip(ds.iterate_episodes(), r.episodes(), strict=True):
            np.testing.assert_array_equal(theirs.actions, mine.actions)
            np.testing.assert_array_equal(theirs.observations["candidates"], mine.observations["candidates"])
            np.testing.assert_array_equal(theirs.infos["planner_choice"], mine.infos["planner_choice"])


def test_shards_of_a_decision_collection_merge_into_the_one_run(dataset, banks, tmp_path):
    import dataclasses

    from tests.dataset.helpers import read_all
    from toolkit.dataset.merge import merge_datasets

    cfg, out = dataset
    parts = []
    for i in range(2):
        parts.append(tmp_path / f"s{i}-v0")
        collect(dataclasses.replace(cfg, shard=(i, 2)), None, parts[-1])
    merge_datasets(parts, tmp_path / "m-v0")
    assert validate(tmp_path / "m-v0").ok
    merged, one = read_all(tmp_path / "m-v0"), read_all(out)
    assert len(merged) == len(one) == 6
    for a, b in zip(merged, one):
        for key, value in b.arrays().items():
            np.testing.assert_array_equal(a.arrays()[key], value, err_msg=key)


def test_validate_and_info_count_decisions(dataset):
    _, out = dataset
    r = runner.invoke(app, ["dataset", "validate", str(out)])
    assert r.exit_code == 0 and r.stdout.strip().endswith("6 episodes, 42 decisions"), r.output
    r = runner.invoke(app, ["dataset", "info", str(out)])
    assert r.exit_code == 0 and "42 decisions" in r.stdout and "deciding among up to 8 candidates every 5 steps" in r.stdout
