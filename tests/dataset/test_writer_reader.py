"""Writer and reader: a hand-made episode round trip (every array, every attribute),
the crash-safe layout while writing, the consolidated file after, chunks per episode."""

import json

import h5py
import numpy as np
import pytest

from tests.dataset.conftest import SIM, config
from tests.dataset.helpers import assert_episode_equal
from toolkit.dataset import schema
from toolkit.dataset.metadata import build_metadata
from toolkit.dataset.episode import Episode
from toolkit.dataset.reader import RolloutReader
from toolkit.dataset.validate import validate
from toolkit.dataset.writer import DatasetWriter
from toolkit.errors import AutosearchError
from toolkit.worldgen.bank import WorldBank


def fake_episode(n, rng, collided, index):
    """An episode of n steps with random values inside SIM's spaces."""
    k, s, b = len(SIM.crop_scales), SIM.crop_size, SIM.lidar_beams
    term = np.zeros(n, bool)
    trunc = np.zeros(n, bool)
    (term if collided else trunc)[-1] = True
    return Episode(
        observations={
            "last_action": np.stack([rng.random(n + 1), rng.uniform(-1, 1, n + 1)], 1).astype(np.float32),
            "lidar": rng.random((n + 1, b), dtype=np.float32),
            "map": rng.integers(0, 3, (n + 1, k, s, s), dtype=np.uint8),
            "searched": rng.integers(0, 2, (n + 1, k, s, s), dtype=np.uint8),
            "time": (np.arange(n + 1, dtype=np.float32) / SIM.max_steps)[:, None],
        },
        actions=np.stack([rng.uniform(0, 0.6, n), rng.uniform(-1.25, 1.25, n)], 1).astype(np.float32),
        rewards=rng.normal(size=n).astype(np.float32),
        terminations=term,
        truncations=trunc,
        infos={
            "pose": rng.normal(size=(n + 1, 3)).astype(np.float32),
            "searched_m2": np.cumsum(rng.random(n + 1)).astype(np.float32),
            "coverage": rng.random(n + 1).astype(np.float32),
            "world": np.zeros(n + 1, np.int32),
            "alpha": np.full(n + 1, 0.3, np.float32),
            "artifacts_found": np.minimum(np.arange(n + 1) // 3, 2).astype(np.int32),
        },
        attrs={"seed": 7, "episode_index": index, "world": "rooms", "method": "camera-frontier", "alpha": 0.3,
               "searched_m2": 1.5, "search_speed": 0.25, "coverage": 0.01, "collision": collided},
    )


@pytest.fixture()
def metadata(bank_file):
    cfg = config(bank_file, world_names=("rooms",))
    return build_metadata(cfg, WorldBank.load(bank_file, names=["rooms"]), "test/fake-v0", ["test"])


def test_round_trip_every_array(tmp_path, metadata):
    rng = np.random.default_rng(0)
    # written out of run order (episode_index 2 finishes first): finish() restores it
    eps = [fake_episode(5, rng, False, 2), fake_episode(SIM.max_steps, rng, False, 0), fake_episode(1, rng, True, 1)]
    w = DatasetWriter(tmp_path / "fake-v0", metadata)
    assert w.add(eps[:1]) == [0]
    assert w.add(eps[1:]) == [1, 2]
    # while collecting: part files, and a main file of external links
    with h5py.File(tmp_path / "fake-v0/data/main_data.hdf5") as fh:
        assert isinstance(fh.get("episode_2", getlink=True), h5py.ExternalLink)
    assert len(list((tmp_path / "fake-v0/data/parts").iterdir())) == 2
    with RolloutReader(tmp_path / "fake-v0") as r:
        for k, ep in enumerate(eps):
            assert_episode_equal(r.episode(k), ep)
    assert validate(tmp_path / "fake-v0").ok
    w.finish(complete=True)
    # after: one self-contained file in run order, no parts
    assert not (tmp_path / "fake-v0/data/parts").exists()
    meta = json.loads((tmp_path / "fake-v0/data/metadata.json").read_text())
    assert meta["total_episodes"] == 3 and meta["total_steps"] == 5 + SIM.max_steps + 1
    assert meta["collection"]["complete"] is True
    with RolloutReader(tmp_path / "fake-v0") as r:
        assert r.file.get("episode_0", getlink=True).__class__ is h5py.HardLink
        for k, ep in enumerate([eps[1], eps[2], eps[0]]):
            got = r.episode(k)
            assert got.attrs["id"] == k and got.attrs["total_steps"] == len(ep)
            assert_episode_equal(got, ep)
        assert list(r.lengths) == [SIM.max_steps, 1, 5]
    assert validate(tmp_path / "fake-v0").ok


def test_chunks_compression_and_no_pickles(tmp_path, metadata):
    rng = np.random.default_rng(1)
    w = DatasetWriter(tmp_path / "c-v0", metadata)
    w.add([fake_episode(SIM.max_steps, rng, False, 0)])
    w.finish(complete=True)
    with h5py.File(tmp_path / "c-v0/data/main_data.hdf5") as fh:
        seen = []

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                seen.append(name)
                assert obj.chunks[0] == obj.shape[0], name  # one chunk holds the episode
                assert obj.compression == "gzip" and obj.fletcher32, name
                assert obj.dtype.kind in "fiub", name  # numbers only: nothing pickled

        fh.visititems(visit)
        assert len(seen) == 15  # 5 observations, actions, rewards, 2 flags, 6 infos
        for value in fh["episode_0"].attrs.values():
            assert isinstance(value, (str, np.generic, int, float)), value


def test_killed_between_main_and_metadata(tmp_path, metadata, monkeypatch):
    """The one window with two renames: main_data.hdf5 already links the new episodes,
    metadata.json does not count them yet. Readers and Minari use the metadata's count."""
    rng = np.random.default_rng(2)
    w = DatasetWriter(tmp_path / "k-v0", metadata)
    w.add([fake_episode(4, rng, False, 0)])

    def die():
        raise KeyboardInterrupt

    monkeypatch.setattr(w, "_commit", die)
    with pytest.raises(KeyboardInterrupt):
        w.add([fake_episode(3, rng, False, 1)])
    report = validate(tmp_path / "k-v0")
    assert report.ok and report.episodes == 1 and report.steps == 4
    assert any("past total_episodes=1" in n for n in report.notes)
    with RolloutReader(tmp_path / "k-v0") as r:
        assert len(r) == 1 and list(r.lengths) == [4]


def test_writer_refuses_to_replace_what_is_not_a_dataset(tmp_path, metadata):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("precious")
    with pytest.raises(AutosearchError, match="already exists"):
        DatasetWriter(tmp_path / "mine", metadata)
    with pytest.raises(AutosearchError, match="not a dataset folder: refusing"):
        DatasetWriter(tmp_path / "mine", metadata, force=True)
    assert (tmp_path / "mine" / "thesis.tex").read_text() == "precious"
    DatasetWriter(tmp_path / "ds-v0", metadata)
    DatasetWriter(tmp_path / "ds-v0", metadata, force=True)  # a dataset may be replaced with force
    # Minari's <root>/<namespace>/<name>-vN: missing parents are created
    DatasetWriter(tmp_path / "root" / "autosearch" / "such-v0", metadata)
    assert (tmp_path / "root" / "autosearch" / "such-v0").is_dir()
    (tmp_path / "afile").write_text("x")
    with pytest.raises(AutosearchError, match="is a file, not a folder"):
        DatasetWriter(tmp_path / "afile" / "such-v0", metadata)


def test_spaces_have_true_bounds():
    space = schema.observation_space(SIM)
    assert list(space["subspaces"]) == ["last_action", "lidar", "map", "searched", "time"]
    m = space["subspaces"]["map"]
    assert m["dtype"] == "uint8" and m["shape"] == [2, 12, 12] and np.max(m["high"]) == 2 and np.min(m["low"]) == 0
    assert np.max(space["subspaces"]["searched"]["high"]) == 1
    assert schema.action_space(SIM)["high"] == [pytest.approx(0.6), 1.25]
    no_crops = schema.observation_space(type(SIM)(crop_size=0))
    assert "map" not in no_crops["subspaces"]


def test_dataset_ids():
    assert schema.parse_dataset_id("autosearch/cfe-v3") == ("autosearch", "cfe", 3)
    assert schema.folder_dataset_id("cfe-v2") == "autosearch/cfe-v2"
    assert schema.folder_dataset_id("cfe-v2", "lab/cfe-v2") == "lab/cfe-v2"
    # a folder without -vN breaks Minari's listing of every dataset beside it: refused
    with pytest.raises(AutosearchError, match=r"'my run' must be named NAME-vN, e.g. my_run-v0"):
        schema.folder_dataset_id("my run")
    with pytest.raises(AutosearchError, match=r"'lab/cfe-v1' needs its folder named cfe-v1, not 'cfe-v2'"):
        schema.folder_dataset_id("cfe-v2", "lab/cfe-v1")
    with pytest.raises(AutosearchError, match="namespace/name-vN"):
        schema.parse_dataset_id("cfe")


def test_minari_serialises_our_spaces_identically():
    serialization = pytest.importorskip("minari.serialization")
    gym = pytest.importorskip("gymnasium")
    b = SIM.lidar_beams
    box = gym.spaces.Box
    ours = gym.spaces.Dict({
        "lidar": box(0.0, 1.0, (b,), np.float32),
        "map": box(0, 2, (2, 12, 12), np.uint8),
        "searched": box(0, 1, (2, 12, 12), np.uint8),
        "last_action": box(np.array([0.0, -1.0], np.float32), np.array([1.0, 1.0], np.float32), (2,), np.float32),
        "time": box(0.0, 1.0, (1,), np.float32),
    })
    assert serialization.serialize_space(ours) == schema.space_json(schema.observation_space(SIM))
    act = box(np.array([0.0, -1.25], np.float32), np.array([0.6, 1.25], np.float32), (2,), np.float32)
    assert serialization.serialize_space(act) == schema.space_json(schema.action_space(SIM))
