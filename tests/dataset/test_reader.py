"""Shuffled mini-batches: every transition once per pass, the right rows gathered,
reproducible per seed, sequences; the PyTorch dataset and its spec check."""

import dataclasses

import numpy as np
import pytest

from tests.dataset.conftest import SIM
from tests.dataset.helpers import read_all
from toolkit.dataset import schema
from toolkit.dataset.reader import RolloutReader
from toolkit.errors import AutosearchError
from toolkit.sim import observation

ALL = ("observations", "actions", "rewards", "terminations", "truncations", "next_observations", "index")


@pytest.mark.parametrize("buffer, prefetch", [(25, True), (1000, False), (7, False)])
def test_batches_cover_every_transition_once(random_dataset, buffer, prefetch):
    eps = read_all(random_dataset)
    with RolloutReader(random_dataset) as r:
        batches = list(r.iter_batches(batch_size=16, buffer_transitions=buffer, fields=ALL, decode=False,
                                      seed=4, prefetch=prefetch))
    total = sum(len(e) for e in eps)
    sizes = [len(b["actions"]) for b in batches]
    assert sum(sizes) == total and all(s == 16 for s in sizes[:-1])
    index = np.concatenate([b["index"] for b in batches])
    assert sorted(map(tuple, index)) == [(k, t) for k, e in enumerate(eps) for t in range(len(e))]
    assert not np.array_equal(index[:, 1], np.sort(index[:, 1]))  # shuffled
    for b in batches:  # each row is the transition it claims to be
        for row, (k, t) in enumerate(b["index"]):
            e = eps[k]
            assert np.array_equal(b["actions"][row], e.actions[t])
            assert b["rewards"][row] == e.rewards[t] and b["terminations"][row] == e.terminations[t]
            for key in e.observations:
                assert np.array_equal(b["observations"][key][row], e.observations[key][t])
                assert np.array_equal(b["next_observations"][key][row], e.observations[key][t + 1])


def test_batches_are_reproducible_and_decoded(random_dataset):
    with RolloutReader(random_dataset) as r:
        a = [b["index"] for b in r.iter_batches(batch_size=32, seed=1, fields=("index",))]
        b = [b["index"] for b in r.iter_batches(batch_size=32, seed=1, fields=("index",), prefetch=False)]
        c = [b["index"] for b in r.iter_batches(batch_size=32, seed=2, fields=("index",))]
        assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
        assert not all(np.array_equal(x, y) for x, y in zip(a, c))
        first = next(r.iter_batches(batch_size=8, fields=("observations", "index")))
        k, t = first["index"][0]
        ep = r.episode(int(k))
    m = first["observations"]["map"][0]
    assert m.dtype == np.float32 and set(np.unique(m)) <= {0.0, 0.5, 1.0}
    assert np.array_equal(m, ep.observations["map"][t] * np.float32(0.5))


def test_sequences(random_dataset):
    eps = read_all(random_dataset)
    with RolloutReader(random_dataset) as r:
        batches = list(r.iter_batches(batch_size=5, seq_len=4, fields=("observations", "actions", "index"),
                                      decode=False, buffer_transitions=30))
    windows = np.concatenate([b["index"] for b in batches])
    assert len(windows) == sum(max(len(e) - 3, 0) for e in eps)
    b = batches[0]
    assert b["actions"].shape == (5, 4, 2) and b["observations"]["map"].shape == (5, 4, 2, 12, 12)
    k, t = b["index"][0]
    assert np.array_equal(b["actions"][0], eps[k].actions[t: t + 4])
    assert np.array_equal(b["observations"]["lidar"][0], eps[k].observations["lidar"][t: t + 4])
    # stride 4: windows that do not overlap, begun at steps 0, 4, 8, ... of each episode
    with RolloutReader(random_dataset) as r:
        idx = np.concatenate([b["index"] for b in r.iter_batches(batch_size=5, seq_len=4, stride=4,
                                                                   fields=("index",), shuffle=False)])
    assert idx.tolist() == [[k, t] for k, e in enumerate(eps) for t in range(0, len(e) - 3, 4)]
    # first 2: windows begun at steps 2, 6, 10, ...
    with RolloutReader(random_dataset) as r:
        idx = np.concatenate([b["index"] for b in r.iter_batches(batch_size=5, seq_len=4, stride=4, first=2,
                                                                   fields=("index",), shuffle=False)])
        with pytest.raises(AutosearchError, match="first must be in \\[0, stride\\)"):
            next(r.iter_batches(seq_len=4, stride=4, first=4))
    assert idx.tolist() == [[k, t] for k, e in enumerate(eps) for t in range(2, len(e) - 3, 4)]


def test_episode_subset_and_bad_arguments(random_dataset):
    with RolloutReader(random_dataset) as r:
        got = np.concatenate([b["index"] for b in r.iter_batches(episodes=[1, 3], fields=("index",))])
        assert set(got[:, 0]) == {1, 3}
        with pytest.raises(AutosearchError, match="unknown batch field"):
            next(r.iter_batches(fields=("observation",)))
        with pytest.raises(AutosearchError, match="not in the dataset"):
            next(r.iter_batches(obs_keys=("camera",)))
        with pytest.raises(AutosearchError, match="out of range"):
            r.episode(99)


def test_torch_dataset_and_spec_check(random_dataset):
    torch = pytest.importorskip("torch")
    from toolkit.dataset.reader import TransitionDataset

    ds = TransitionDataset(random_dataset, sim_config=SIM, batch_size=16, fields=("observations", "actions", "index"))
    loader = torch.utils.data.DataLoader(ds, batch_size=None)
    batches = list(loader)
    assert len(batches) == len(ds) == -(-ds.samples // 16)
    b = batches[0]
    assert isinstance(b["actions"], torch.Tensor) and b["actions"].shape == (16, 2)
    assert b["observations"]["map"].dtype == torch.float32 and b["observations"]["map"].shape == (16, 2, 12, 12)
    assert b["observations"]["lidar"].shape == (16, SIM.lidar_beams)
    seen = torch.cat([x["index"] for x in batches])
    assert len(seen) == ds.samples and len({tuple(i) for i in seen.tolist()}) == ds.samples
    second = list(loader)  # a new pass reshuffles
    assert not torch.equal(second[0]["index"], b["index"])
    with pytest.raises(AutosearchError) as exc:
        TransitionDataset(random_dataset, sim_config=SIM.__class__(**{**SIM.to_dict(), "lidar_beams": 36,
                                                                      "crop_scales": (1, 2)}))
    assert "lidar_beams=16 (dataset) vs 36 (config)" in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(AutosearchError, match="crop_size=12 \\(dataset\\) vs 32"):
        RolloutReader(random_dataset, sim_config=SIM.__class__(crop_scales=(1, 2), lidar_beams=16, max_steps=20))


def test_torch_epochs_and_workers(random_dataset):
    torch = pytest.importorskip("torch")
    from toolkit.dataset.reader import TransitionDataset

    ds = TransitionDataset(random_dataset, batch_size=8, fields=("index",))
    ds.set_epoch(3)
    a = torch.cat([b["index"] for b in ds])
    b = torch.cat([b["index"] for b in ds])
    ds.set_epoch(4)
    c = torch.cat([b["index"] for b in ds])
    assert torch.equal(a, b) and not torch.equal(a, c)
    torch.manual_seed(0)
    loader = torch.utils.data.DataLoader(ds, batch_size=None, num_workers=2)
    got = torch.cat([b["index"] for b in loader])
    assert sorted(map(tuple, got.tolist())) == sorted(map(tuple, a.tolist()))  # two workers, every transition once


def test_a_dataset_from_before_pooled_crops_counts_as_point_sampled():
    # Metadata written before SimConfig.crop_pooling existed lacks the key: its crops
    # are point-sampled codes (map 0..2, searched 0..1).
    saved = {k: v for k, v in SIM.to_dict().items() if k != "crop_pooling"}
    assert observation.spec_mismatch(saved, SIM) == []
    assert observation.spec_mismatch(saved, dataclasses.replace(SIM, crop_pooling=True)) == [
        "crop_pooling=False (dataset) vs True (config)"]
    assert schema.stored_levels(saved) == {"map": 2, "searched": 1}
    assert schema.stored_levels({**saved, "crop_pooling": True}) == {"map": 2, "searched": 200}
