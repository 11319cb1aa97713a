"""WorldBank: round trip, listing, byte-identical writes, atomic append, bad files."""

import json

import h5py
import numpy as np
import pytest

from toolkit.errors import AutosearchError
from toolkit.provenance import file_sha256
from toolkit.worldgen.bank import FORMAT, WorldBank
from toolkit.worldgen.world import World


def room(name, h=20, w=30, split=""):
    g = np.ones((h, w), np.uint8)
    g[1:-1, 1:-1] = 0
    g[h // 2, 5:10] = 1
    return World(g, 0.5, (-1.0, 2.0), (2.25, 4.25, 0.5), name=name, kind="image", difficulty=0.3, split=split,
                 provenance={"source": f"{name}.png", "nested": {"list": [1, 2.5, "x"]}})


def test_round_trip_is_identical(tmp_path):
    worlds = [room("a"), room("b", 40, 25, "train"), room("c", split="test")]
    path = tmp_path / "bank.h5"
    WorldBank(worlds).save(path)
    back = WorldBank.load(path)
    assert back.names == ["a", "b", "c"]
    for w, b in zip(worlds, back):
        assert np.array_equal(w.grid, b.grid) and b.grid.dtype == np.uint8
        assert w.metadata() == b.metadata()
    assert WorldBank.load(path, split="train").names == ["b"]
    assert WorldBank.load(path, names=["c", "a"]).names == ["c", "a"]


def test_index_lists_without_grids_and_holds_areas(tmp_path):
    path = tmp_path / "bank.h5"
    WorldBank([room("a")]).save(path)
    (entry,) = WorldBank.index(path)
    # 18 x 28 inner cells minus the 5-cell wall, 0.25 m² each.
    assert entry["free_area_m2"] == pytest.approx((18 * 28 - 5) * 0.25)
    assert entry["reachable_area_m2"] == entry["free_area_m2"]
    assert entry["shape"] == [20, 30]
    with h5py.File(path) as fh:
        assert fh.attrs["format"] == FORMAT
        assert fh["worlds/000000/grid"].compression == "gzip"
        assert json.loads(fh["worlds/000000"].attrs["meta"])["name"] == "a"


def test_same_worlds_give_same_bytes(tmp_path):
    WorldBank([room("a"), room("b")]).save(tmp_path / "1.h5")
    WorldBank([room("a"), room("b")]).save(tmp_path / "2.h5")
    assert file_sha256(tmp_path / "1.h5") == file_sha256(tmp_path / "2.h5")


def test_duplicate_names_refused():
    with pytest.raises(AutosearchError, match="already in the bank"):
        WorldBank([room("a"), room("a")])


def test_append_adds_and_failed_append_keeps_old_file(tmp_path):
    path = tmp_path / "bank.h5"
    WorldBank([room("a")]).save(path)
    WorldBank.append_to(path, [room("b")])
    assert WorldBank.load(path).names == ["a", "b"]
    before = file_sha256(path)
    with pytest.raises(AutosearchError):
        WorldBank.append_to(path, [room("a")])
    assert file_sha256(path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bank.h5"]  # no temp left


def test_interrupted_save_leaves_old_file(tmp_path, monkeypatch):
    path = tmp_path / "bank.h5"
    WorldBank([room("a")]).save(path)
    before = file_sha256(path)

    class Boom(Exception):
        pass

    def explode(self):
        raise Boom

    monkeypatch.setattr(World, "metadata", explode)
    with pytest.raises(Boom):
        WorldBank([room("b")]).save(path)
    assert file_sha256(path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bank.h5"]


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda p: None, "not found"),
        (lambda p: p.write_bytes(b"not hdf5 at all"), "not a readable HDF5"),
        (lambda p: h5py.File(p, "w").close(), "not an autosearch world bank"),
    ],
)
def test_bad_files(tmp_path, make, message):
    path = tmp_path / "x.h5"
    make(path)
    with pytest.raises(AutosearchError, match=message):
        WorldBank.index(path)


def test_other_version_and_truncated_file(tmp_path):
    path = tmp_path / "bank.h5"
    WorldBank([room("a")]).save(path)
    with h5py.File(path, "a") as fh:
        fh.attrs["format_version"] = 99
    with pytest.raises(AutosearchError, match="format version 99"):
        WorldBank.load(path)
    WorldBank([room("a")]).save(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(AutosearchError, match="HDF5|damaged"):
        WorldBank.load(path)


def test_damaged_grid_is_detected(tmp_path):
    path = tmp_path / "bank.h5"
    WorldBank([room("a")]).save(path)
    with h5py.File(path, "a") as fh:
        fh["worlds/000000/grid"][5, 5] = 1
    with pytest.raises(AutosearchError, match="checksum"):
        WorldBank.load(path)


def test_missing_names_are_listed(tmp_path):
    path = tmp_path / "bank.h5"
    WorldBank([room("a")]).save(path)
    with pytest.raises(AutosearchError, match="'zz' not in"):
        WorldBank.load(path, names=["zz"])


def test_written_files_get_the_usual_permissions(tmp_path):
    # Regression: atomic writes through mkstemp left banks readable by their owner only.
    import os
    import stat

    old = os.umask(0o022)
    try:
        WorldBank([room("a")]).save(tmp_path / "b.h5")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "b.h5").stat().st_mode) == 0o644
