"""The shipped default banks: what they hold, and that they rebuild byte for byte."""

from tests.conftest import REPO
from toolkit.provenance import file_sha256
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.defaults import PROCEDURAL_FILE, SUBT_FILE, SUBT_WORLDS, build_default_worlds

DATA = REPO / "data" / "worlds"


def test_shipped_subt_bank_holds_every_course_with_its_dot_check():
    index = WorldBank.index(DATA / SUBT_FILE)
    assert [e["name"] for e in index] == list(SUBT_WORLDS)
    for e in index:
        prov = e["provenance"]
        assert prov["licence"] == "Apache-2.0" and "osrf/subt" in prov["source"]
        dot = prov["dot_check"]
        assert dot["edges_joined"] == dot["edges"] > 0 and not dot["failing"], e["name"]
        assert e["reachable_area_m2"] > 15_000  # every course is a sizeable building or mine


def test_shipped_procedural_bank_has_train_and_test_splits():
    index = WorldBank.index(DATA / PROCEDURAL_FILE)
    splits = {s: [e for e in index if e["split"] == s] for s in ("train", "test")}
    assert len(splits["train"]) == 36 and len(splits["test"]) == 18
    for split in splits.values():
        kinds = {e["kind"] for e in split}
        sizes = {e["shape"][0] * e["resolution"] for e in split}
        difficulties = [e["difficulty"] for e in split]
        assert kinds == {"tunnel", "urban"} and sizes == {100.0, 200.0, 300.0}
        assert min(difficulties) == 0.0 and max(difficulties) == 1.0
    seeds = [e["provenance"]["seed"] for e in index]
    assert len(set(seeds)) == len(seeds)  # no two worlds share a layout seed
    for e in index:
        # generated worlds keep only the reachable region
        assert e["free_area_m2"] == e["reachable_area_m2"]


def test_default_banks_rebuild_byte_for_byte(shared_dir, tmp_path):
    build_default_worlds(tmp_path, shared_dir / "subt")
    for name in (SUBT_FILE, PROCEDURAL_FILE):
        assert file_sha256(tmp_path / name) == file_sha256(DATA / name), name
