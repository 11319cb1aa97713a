"""Minari (a test extra) opens a dataset we wrote, unchanged, and reads our episodes."""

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
