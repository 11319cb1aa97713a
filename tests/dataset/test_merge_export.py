"""merge: shards of one run join into that run; other datasets concatenate with their
world indices remapped; incompatible or overlapping sources are refused. export: D4RL's
flat arrays, episode ends at terminals | timeouts."""

import json
import shutil

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from cli import app
from tests.dataset.conftest import SIM, collect_to, corridor, two_rooms
from tests.dataset.helpers import assert_episode_equal, read_all
from tests.test_cli_worlds import one_line_error
from toolkit.dataset.merge import merge_datasets
from toolkit.dataset.validate import validate
from toolkit.errors import AutosearchError
from toolkit.sim import observation
from toolkit.worldgen.bank import WorldBank

runner = CliRunner()


@pytest.fixture(scope="module")
def shards(tmp_path_factory, bank_file):
    """The CFE run of the session fixture, collected as two shards with other --envs."""
    root = tmp_path_factory.mktemp("shards")
    collect_to(root / "s0-v0", bank_file, shard=(0, 2), envs=2)
    collect_to(root / "s1-v0", bank_file, shard=(1, 2), envs=1)
    return root / "s0-v0", root / "s1-v0"


def test_merged_shards_equal_one_run(shards, cfe_dataset, tmp_path):
    # given in reverse order: shards of one run are put back in the run's order
    r = runner.invoke(app, ["dataset", "merge", str(shards[1]), str(shards[0]), "--out", str(tmp_path / "m-v0")])
    assert r.exit_code == 0, r.output
    assert "shards of one run" in r.stdout and "6 episodes" in r.stdout
    assert validate(tmp_path / "m-v0").ok
    merged, one = read_all(tmp_path / "m-v0"), read_all(cfe_dataset)
    assert len(merged) == len(one) == 6
    for a, b in zip(merged, one):
        assert_episode_equal(a, b)
    meta = json.loads((tmp_path / "m-v0/data/metadata.json").read_text())
    assert meta["dataset_id"] == "autosearch/m-v0" and meta["total_steps"] == 120
    assert meta["collection"]["complete"] is True and meta["collection"]["shards_of_one_run"] is True
    assert [s["shard"] for s in meta["collection"]["merged_from"]] == [[1, 2], [0, 2]]
    # one env collected them all: its env_spec stays (recover_environment rebuilds it)
    assert meta["env_spec"] == json.loads((cfe_dataset / "data/metadata.json").read_text())["env_spec"]


def test_a_shard_from_before_pooled_crops_merges_with_a_new_one(shards, cfe_dataset, tmp_path):
    # A shard collected before SimConfig.crop_pooling existed has no such key in its
    # metadata; it is the same run as a shard that says crop_pooling false.
    old = tmp_path / "old-v0"
    shutil.copytree(shards[0], old)
    meta_file = old / "data" / "metadata.json"
    meta = json.loads(meta_file.read_text())
    del meta["sim_config"]["crop_pooling"], meta["collection"]["config"]["sim"]["crop_pooling"]
    meta_file.write_text(json.dumps(meta))
    merge_datasets([old, shards[1]], tmp_path / "m-v0")
    assert json.loads((tmp_path / "m-v0/data/metadata.json").read_text())["collection"]["shards_of_one_run"]
    for a, b in zip(read_all(tmp_path / "m-v0"), read_all(cfe_dataset), strict=True):
        assert_episode_equal(a, b)


def test_merge_refuses_overlap_mismatch_and_existing(shards, bank_file, tmp_path):
    with pytest.raises(AutosearchError, match="given twice"):
        merge_datasets([shards[0], shards[0]], tmp_path / "x-v0")
    collect_to(tmp_path / "again-v0", bank_file, shard=(0, 2), envs=3)
    with pytest.raises(AutosearchError, match="episode_index 0 is in both"):
        merge_datasets([shards[0], tmp_path / "again-v0"], tmp_path / "x-v0")
    collect_to(tmp_path / "short-v0", bank_file, episodes=2, sim=SIM.__class__(**{**SIM.to_dict(), "max_steps": 10,
                                                                             "crop_scales": (1, 2)}))
    with pytest.raises(AutosearchError, match="sim_config differ: max_steps=20 vs 10"):
        merge_datasets([shards[0], tmp_path / "short-v0"], tmp_path / "x-v0")
    with pytest.raises(AutosearchError, match="is the input"):
        merge_datasets([shards[0], shards[1]], shards[1])
    # a folder holding the sources: --force would delete them
    one_line_error(runner.invoke(app, ["dataset", "merge", str(shards[0]), "--out", str(shards[1].parent)]),
                   "holds the input")
    assert not (tmp_path / "x-v0").exists()


def test_merge_of_other_banks_remaps_worlds(cfe_dataset, tmp_path):
    bank2 = tmp_path / "other.h5"
    WorldBank([corridor("tunnel"), two_rooms("rooms")]).save(bank2)  # another bank: rooms is world 1 there
    collect_to(tmp_path / "b-v0", bank2, method="random", episodes=4, envs=2, seed=9)
    res = merge_datasets([cfe_dataset, tmp_path / "b-v0"], tmp_path / "m-v0")
    assert res.episodes == 10 and not res.shards_of_one_run
    assert validate(tmp_path / "m-v0").ok
    meta = json.loads((tmp_path / "m-v0/data/metadata.json").read_text())
    names = [(w["name"], w["bank"]) for w in meta["worlds"]]
    assert names == [("rooms", 0), ("corridor", 0), ("tunnel", 1), ("rooms", 1)]
    assert meta["policy"]["method"] == "mixed" and meta["seed"] is None
    assert "env_spec" not in meta  # two banks: no one env reproduces them
    for ep in read_all(tmp_path / "m-v0"):
        w = meta["worlds"][int(ep.infos["world"][0])]
        assert w["name"] == ep.attrs["world"] and np.all(ep.infos["world"] == ep.infos["world"][0])
    merged = read_all(tmp_path / "m-v0")
    for a, b in zip(merged[6:], read_all(tmp_path / "b-v0")):
        assert np.array_equal(a.observations["map"], b.observations["map"]) and a.attrs["seed"] == 9


@pytest.mark.parametrize("layout", ["flat", "dict"])
def test_export_d4rl(random_dataset, tmp_path, layout):
    out = tmp_path / f"d4rl_{layout}.h5"
    r = runner.invoke(app, ["dataset", "export", "--format", "d4rl", str(random_dataset), "--out", str(out),
                            "--obs-layout", layout])
    assert r.exit_code == 0, r.output
    eps = read_all(random_dataset)
    n = sum(len(e) for e in eps)
    with h5py.File(out) as fh:
        assert fh.attrs["format"] == "autosearch.d4rl"
        assert json.loads(fh.attrs["metadata"])["dataset_id"] == "autosearch/rnd-v0"
        assert fh["actions"].shape == (n, 2) and fh["rewards"].shape == (n,)
        term, time_out = fh["terminals"][()], fh["timeouts"][()]
        assert term.dtype == bool and time_out.dtype == bool
        assert np.array_equal(term, np.concatenate([e.terminations for e in eps]))
        assert np.array_equal(time_out, np.concatenate([e.truncations for e in eps]))
        ends = np.flatnonzero(term | time_out) + 1
        assert list(ends) == list(np.cumsum([len(e) for e in eps]))  # episodes end at terminals | timeouts
        assert term.any() and time_out.any()
        assert np.array_equal(fh["actions"][()], np.concatenate([e.actions for e in eps]))
        for key in ("pose", "searched_m2", "world", "alpha", "episode", "step"):
            assert fh[f"infos/{key}"].shape[0] == n
        assert np.array_equal(fh["infos/pose"][()], np.concatenate([e.infos["pose"][:-1] for e in eps]))
        assert np.array_equal(fh["infos/step"][:len(eps[0])], np.arange(len(eps[0])))
        last = len(eps[0]) - 1
        if layout == "flat":
            layout_attr = json.loads(fh.attrs["observation_layout"])
            assert [x["key"] for x in layout_attr] == list(observation.KEYS)
            d = layout_attr[-1]["stop"]
            assert fh["observations"].shape == (n, d) and fh["observations"].dtype == np.float32
            final = observation.decode({k: v[-1:] for k, v in eps[0].observations.items()})
            row = fh["next_observations"][last]
            for x in layout_attr:
                assert np.array_equal(row[x["start"]: x["stop"]], final[x["key"]].reshape(-1)), x["key"]
        else:
            assert fh["observations/map"].dtype == np.uint8
            assert np.array_equal(fh["next_observations/map"][last], eps[0].observations["map"][-1])
            assert np.array_equal(fh["observations/lidar"][1], eps[0].observations["lidar"][1])


def test_export_refuses(random_dataset, tmp_path):
    one_line_error(runner.invoke(app, ["dataset", "export", "--format", "rlds", str(random_dataset), "--out",
                                       str(tmp_path / "x.h5")]), "unknown export format")
    (tmp_path / "x.h5").write_text("old")
    one_line_error(runner.invoke(app, ["dataset", "export", str(random_dataset), "--out", str(tmp_path / "x.h5")]),
                   "already exists")
    one_line_error(runner.invoke(app, ["dataset", "export", str(tmp_path), "--out", str(tmp_path / "y.h5")]),
                   "not a dataset folder")
    assert (tmp_path / "x.h5").read_text() == "old" and not (tmp_path / "y.h5").exists()


def test_info(cfe_dataset):
    r = runner.invoke(app, ["dataset", "info", str(cfe_dataset)])
    assert r.exit_code == 0, r.output
    assert "autosearch/cfe-v0" in r.stdout and "complete" in r.stdout and "6 episodes, 120 transitions" in r.stdout
    assert "rooms" in r.stdout and "corridor" in r.stdout
    r = runner.invoke(app, ["dataset", "info", str(cfe_dataset), "--json"])
    info = json.loads(r.stdout)
    eps = read_all(cfe_dataset)
    speeds = [e.attrs["search_speed"] for e in eps if e.attrs["world"] == "rooms"]
    rooms = next(w for w in info["worlds"] if w["world"] == "rooms")
    assert rooms["episodes"] == 3 and rooms["speed_mean"] == pytest.approx(np.mean(speeds))
    assert info["steps"] == 120 and info["policy"] == "camera-frontier" and info["collection"]["complete"]
