"""Artifacts in datasets: the artifacts_found info recorded per step, checked by the
validator (and not required of datasets collected before it existed), kept by merge."""

import dataclasses
import json
import shutil

import h5py
import numpy as np

from tests.dataset.conftest import SIM, collect_to, two_rooms
from toolkit.dataset.merge import merge_datasets
from toolkit.dataset.reader import RolloutReader
from toolkit.dataset.validate import validate
from toolkit.worldgen.artifacts import Artifact
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.world import World

# In view from the start (2, 2) facing +x, 2.25 m ahead; and one in the far room.
ARTS = (Artifact("Gas", 4.25, 2.25), Artifact("Vent", 17.25, 9.25))


def artifact_bank(tmp_path):
    world = World(two_rooms().grid, 0.5, (0.0, 0.0), (2.0, 2.0, 0.0), name="rooms", artifacts=ARTS)
    path = tmp_path / "arts.h5"
    WorldBank([world]).save(path)
    return path


def test_collect_records_artifacts_found_per_step(tmp_path):
    bank = artifact_bank(tmp_path)
    sim = dataclasses.replace(SIM, random_start=False, max_steps=60)
    collect_to(tmp_path / "a-v0", bank, episodes=2, envs=2, sim=sim, method="oracle-camera-frontier",
               alpha_range=(0.5, 0.5))
    meta = json.loads((tmp_path / "a-v0/data/metadata.json").read_text())
    assert meta["info_fields"]["artifacts_found"]["dtype"] == "int32"
    with RolloutReader(tmp_path / "a-v0") as r:
        for k in range(len(r)):
            found = r.episode(k).infos["artifacts_found"]
            assert found.dtype == np.int32 and found.shape == (len(r.episode(k)) + 1,)
            assert found[0] == 1  # the one in view at the reset
            assert np.all(np.diff(found) >= 0) and found[-1] <= 2
    assert validate(tmp_path / "a-v0").ok


def _drop_artifact_info(path):
    """Make ``path`` look like a dataset collected before artifacts_found existed."""
    f = path / "data/metadata.json"
    meta = json.loads(f.read_text())
    del meta["info_fields"]["artifacts_found"]
    f.write_text(json.dumps(meta))
    with h5py.File(path / "data/main_data.hdf5", "a") as fh:
        for name in fh:
            if "artifacts_found" in fh[f"{name}/infos"]:
                del fh[f"{name}/infos/artifacts_found"]


def test_validator_knows_the_field_and_old_datasets_still_pass(cfe_copy, tmp_path):
    assert validate(cfe_copy).ok
    with h5py.File(cfe_copy / "data/main_data.hdf5", "a") as fh:
        found = fh["episode_1/infos/artifacts_found"][()]
        found[-1] = -1
        del fh["episode_1/infos/artifacts_found"]
        fh.create_dataset("episode_1/infos/artifacts_found", data=found)
    assert validate(cfe_copy).problems == [
        "episode_1/infos/artifacts_found must count up from 0 or more (an artifact stays found)"]
    with h5py.File(cfe_copy / "data/main_data.hdf5", "a") as fh:
        del fh["episode_1/infos/artifacts_found"]
    assert validate(cfe_copy).problems == ["episode_1/infos/artifacts_found is missing"]
    _drop_artifact_info(cfe_copy)  # an old dataset: neither listed nor recorded
    assert validate(cfe_copy).ok


def test_merge_declares_only_what_every_source_recorded(cfe_dataset, random_dataset, tmp_path):
    old = tmp_path / "old-v0"
    shutil.copytree(random_dataset, old)
    _drop_artifact_info(old)
    merge_datasets([cfe_dataset, old], tmp_path / "m-v0")
    meta = json.loads((tmp_path / "m-v0/data/metadata.json").read_text())
    assert "artifacts_found" not in meta["info_fields"] and "pose" in meta["info_fields"]
    assert validate(tmp_path / "m-v0").ok
    merge_datasets([cfe_dataset], tmp_path / "n-v0")
    assert "artifacts_found" in json.loads((tmp_path / "n-v0/data/metadata.json").read_text())["info_fields"]
