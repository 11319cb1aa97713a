"""Minari (a test extra) opens a dataset we wrote, unchanged, and reads our episodes."""

import json
import shutil

import numpy as np
import pytest

from tests.dataset.helpers import read_all, tree_digest

minari = pytest.importorskip("minari")


def test_minari_loads_our_dataset(cfe_dataset, tmp_path, monkeypatch):
    root = tmp_path / "minari"
    (root / "autosearch").mkdir(parents=True)
    shutil.copytree(cfe_dataset, root / "autosearch" / "cfe-v0")
    before = tree_digest(root)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    ds = minari.load_dataset("autosearch/cfe-v0")
    ours = read_all(cfe_dataset)
    assert ds.total_episodes == len(ours) == 6 and ds.total_steps == sum(len(e) for e in ours)
    assert ds.observation_space["map"].high.max() == 2 and ds.observation_space["map"].dtype == np.uint8
    assert ds.action_space.shape == (2,)
    for theirs, mine in zip(ds.iterate_episodes(), ours, strict=True):
        assert len(theirs) == len(mine)
        for key, value in mine.observations.items():
            assert theirs.observations[key].dtype == value.dtype
            assert np.array_equal(theirs.observations[key], value), key
        assert np.array_equal(theirs.actions, mine.actions)
        assert np.array_equal(theirs.rewards, mine.rewards)
        assert np.array_equal(theirs.terminations, mine.terminations)
        assert np.array_equal(theirs.truncations, mine.truncations)
        for key, value in mine.infos.items():
            assert np.array_equal(theirs.infos[key], value), key
    assert "autosearch/cfe-v0" in minari.list_local_datasets()
    sample = ds.sample_episodes(2)
    assert len(sample) == 2
    meta = ds.storage.get_episode_metadata([0])
    assert next(iter(meta))["world"] == ours[0].attrs["world"]
    assert tree_digest(root) == before  # loading did not touch the files


def test_minari_reads_an_interrupted_dataset(bank_file, tmp_path, monkeypatch):
    """Part files and external links, as a killed collector leaves them."""
    from tests.dataset.conftest import config
    from toolkit.dataset.collect import collect
    from toolkit.worldgen.bank import WorldBank

    root = tmp_path / "minari"
    (root / "autosearch").mkdir(parents=True)
    collect(config(bank_file, episodes=4, envs=2), WorldBank.load(bank_file), root / "autosearch" / "part-v0",
            argv=[], consolidate=False)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    ds = minari.load_dataset("autosearch/part-v0")
    ours = read_all(root / "autosearch" / "part-v0")
    for theirs, mine in zip(ds.iterate_episodes(), ours, strict=True):
        assert np.array_equal(theirs.observations["map"], mine.observations["map"])


def minari_root(tmp_path, monkeypatch, *datasets):
    """A Minari root holding copies of ``datasets`` under autosearch/."""
    root = tmp_path / "minari"
    (root / "autosearch").mkdir(parents=True)
    for ds in datasets:
        shutil.copytree(ds, root / "autosearch" / ds.name)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


def test_recover_environment_replays_the_datasets_episodes(cfe_dataset, tmp_path, monkeypatch):
    minari_root(tmp_path, monkeypatch, cfe_dataset)
    ds = minari.load_dataset("autosearch/cfe-v0")
    env = ds.recover_environment()
    from toolkit.gym_env import SearchEnv

    assert isinstance(env.unwrapped, SearchEnv) and env.observation_space == ds.observation_space
    ours = read_all(cfe_dataset)
    seed = json.loads((cfe_dataset / "data" / "metadata.json").read_text())["seed"]
    obs, _ = env.reset(seed=seed)
    for k, episode in enumerate(ours[:3]):
        if k:
            obs, _ = env.reset()
        assert env.unwrapped.worlds[int(env.unwrapped.sim.world[0])].name == episode.attrs["world"]
        for key, value in episode.observations.items():  # the same start, exactly
            assert np.array_equal(obs[key], value[0]), (k, key)
        for t, action in enumerate(episode.actions):
            # the stored actions are the applied ones rounded to float32: the replay stays
            # within that rounding of the recorded run
            obs, reward, term, trunc, info = env.step(action)
            for key, value in episode.observations.items():
                if value.dtype == np.uint8:
                    assert np.mean(obs[key] != value[t + 1]) < 0.01, (k, t, key)
                else:
                    assert np.allclose(obs[key], value[t + 1], atol=1e-4), (k, t, key)
            assert reward == pytest.approx(episode.rewards[t], abs=0.05)
        assert (term, trunc) == (episode.terminations[-1], episode.truncations[-1])


def test_minari_lists_and_shows_a_folder_of_our_datasets(cfe_dataset, random_dataset, tmp_path, monkeypatch):
    from typer.testing import CliRunner
    from minari.cli import app as minari_app

    # one dataset from before env_spec was recorded: listed and loaded all the same
    root = minari_root(tmp_path, monkeypatch, cfe_dataset, random_dataset)
    old = root / "autosearch" / "rnd-v0" / "data" / "metadata.json"
    meta = json.loads(old.read_text())
    del meta["env_spec"]
    old.write_text(json.dumps(meta))
    listed = minari.list_local_datasets()
    assert sorted(listed) == ["autosearch/cfe-v0", "autosearch/rnd-v0"]
    author = json.loads((cfe_dataset / "data" / "metadata.json").read_text())["author"]
    assert author and listed["autosearch/cfe-v0"]["author"] == author  # git's user when --author is not given
    r = CliRunner().invoke(minari_app, ["list", "local"], env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    assert "cfe-v0" in r.output and "rnd-v0" in r.output and "Unknown" not in r.output and author[0] in r.output
    r = CliRunner().invoke(minari_app, ["show", "autosearch/cfe-v0"], env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    assert "Environment Specs" in r.output and "autosearch/Search-v0" in r.output and "autosearch 0.1" not in r.output
    assert minari.load_dataset("autosearch/rnd-v0").total_episodes == 8
    with pytest.raises(ValueError, match="env_spec is None"):  # Minari's own refusal: nothing to rebuild from
        minari.load_dataset("autosearch/rnd-v0").recover_environment()


def test_combined_by_minari_is_refused_naming_the_merge_that_keeps_everything(cfe_dataset, tmp_path, monkeypatch):
    from tests.dataset.conftest import collect_to
    from toolkit.dataset.merge import merge_datasets
    from toolkit.dataset.validate import validate

    other = tmp_path / "src" / "cfe2-v0"
    collect_to(other, json.loads((cfe_dataset / "data" / "metadata.json").read_text())["world_banks"][0]["file"],
               seed=4, episodes=2, envs=2)
    root = minari_root(tmp_path, monkeypatch, cfe_dataset, other)
    both = [minari.load_dataset(i) for i in ("autosearch/cfe-v0", "autosearch/cfe2-v0")]
    combined = minari.combine_datasets(both, "autosearch/both-v0")  # equal env_specs: Minari accepts them
    assert combined.total_episodes == 8 and combined.spec.env_spec == both[0].spec.env_spec
    report = validate(root / "autosearch" / "both-v0")
    assert len(report.problems) == 1
    assert ("made by minari.combine_datasets" in report.problems[0]
            and "autosearch dataset merge autosearch/cfe-v0 autosearch/cfe2-v0" in report.problems[0])
    # the merge it names, with the ids as given to Minari: compressed, valid, loadable
    merge_datasets(["autosearch/cfe-v0", "autosearch/cfe2-v0"], root / "autosearch" / "merged-v0")
    assert validate(root / "autosearch" / "merged-v0").ok
    import h5py

    with h5py.File(root / "autosearch" / "merged-v0" / "data" / "main_data.hdf5") as fh:
        assert fh["episode_7/observations/map"].compression == "gzip"
    merged = minari.load_dataset("autosearch/merged-v0")
    assert merged.total_episodes == 8 and merged.spec.env_spec == both[0].spec.env_spec
