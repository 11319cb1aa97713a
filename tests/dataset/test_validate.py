"""validate: a good dataset passes; each kind of broken file is one problem line (and
a non-zero exit from the CLI); reading never modifies anything."""

import json
import shutil

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from cli import app
from tests.dataset.helpers import tree_digest
from toolkit.dataset.reader import RolloutReader
from toolkit.dataset.validate import validate
from toolkit.errors import AutosearchError

runner = CliRunner()


def edit_meta(path, **changes):
    f = path / "data" / "metadata.json"
    meta = json.loads(f.read_text())
    for key, value in changes.items():
        if value is None:
            del meta[key]
        else:
            meta[key] = value
    f.write_text(json.dumps(meta))


def edit_h5(path, fn):
    with h5py.File(path / "data" / "main_data.hdf5", "a") as fh:
        fn(fh)


def replace(fh, name, data):
    del fh[name]
    fh.create_dataset(name, data=data)


def truncate(path, fraction=0.5):
    f = path / "data" / "main_data.hdf5"
    data = f.read_bytes()
    f.write_bytes(data[: int(len(data) * fraction)])


def nan_reward(fh):
    r = fh["episode_1/rewards"][()]
    r[3] = np.nan
    replace(fh, "episode_1/rewards", r)


def map_out_of_bounds(fh):
    m = fh["episode_0/observations/map"][()]
    m[0, 0, 0, 0] = 7
    replace(fh, "episode_0/observations/map", m)


def early_flag(fh):
    t = fh["episode_2/terminations"][()]
    t[2] = True
    replace(fh, "episode_2/terminations", t)


def no_final_obs(fh):
    replace(fh, "episode_0/observations/lidar", fh["episode_0/observations/lidar"][:-1])


BROKEN = {
    # kind: (how to break the copy, text of the one problem line)
    "other format": (lambda p: edit_meta(p, format="someone.else"), "is a dataset of format 'someone.else'"),
    "other version": (lambda p: edit_meta(p, format_version=2), "version 2; this toolkit reads version 1"),
    "not ours": (lambda p: edit_meta(p, format=None), "has no 'format'"),
    "metadata not JSON": (lambda p: (p / "data/metadata.json").write_text('{"total_ep'), "is not valid JSON"),
    "truncated hdf5": (truncate, "not a readable HDF5 file (truncated or half-written)"),
    "empty hdf5": (lambda p: truncate(p, 0.0), "not a readable HDF5 file"),
    "main file missing": (lambda p: (p / "data/main_data.hdf5").unlink(), "main_data.hdf5 is missing"),
    "missing episode": (lambda p: edit_h5(p, lambda fh: fh.__delitem__("episode_4")), "episode_4 is missing"),
    "missing observation key": (lambda p: edit_h5(p, lambda fh: fh.__delitem__("episode_1/observations/lidar")),
                                "episode_1/observations/lidar is missing"),
    "missing infos": (lambda p: edit_h5(p, lambda fh: fh.__delitem__("episode_3/infos")), "episode_3/infos is missing"),
    "missing info key": (lambda p: edit_h5(p, lambda fh: fh.__delitem__("episode_3/infos/pose")),
                         "episode_3/infos/pose is missing"),
    "missing attribute": (lambda p: edit_h5(p, lambda fh: fh["episode_2"].attrs.__delitem__("seed")),
                          "episode_2: attribute seed is missing"),
    "missing metadata key": (lambda p: edit_meta(p, total_steps=None), "metadata.json has no 'total_steps'"),
    "N rows of observations": (lambda p: edit_h5(p, no_final_obs), "must be (21, 16) (N + 1 rows"),
    "wrong dtype": (lambda p: edit_h5(p, lambda fh: replace(fh, "episode_0/actions", fh["episode_0/actions"][()].astype(np.float64))),
                    "episode_0/actions has dtype float64, must be float32"),
    "flag shape": (lambda p: edit_h5(p, lambda fh: replace(fh, "episode_5/truncations", fh["episode_5/truncations"][:-2])),
                   "episode_5/truncations has shape (18,), must be (20,)"),
    "NaN": (lambda p: edit_h5(p, nan_reward), "episode_1/rewards holds 1 NaN"),
    "out of bounds": (lambda p: edit_h5(p, map_out_of_bounds), "outside the space's bounds"),
    "early end flag": (lambda p: edit_h5(p, early_flag), "episode_2: the episode ends at step 2"),
    "metadata steps disagree": (lambda p: edit_meta(p, total_steps=121), "metadata total_steps=121 but the episodes hold 120"),
    "metadata episodes disagree": (lambda p: edit_meta(p, total_episodes=7), "episode_6 is missing (metadata lists 7"),
    "metadata space disagrees": (lambda p: edit_meta(p, observation_space=json.loads(
        (p / "data/metadata.json").read_text())["observation_space"].replace('"shape": [16]', '"shape": [17]')),
        "observation_space does not match the one of its sim_config"),
    "wrong minari version": (lambda p: edit_meta(p, minari_version="0.5.4"), "minari_version is '0.5.4'"),
    "jpeg": (lambda p: edit_meta(p, jpeg_encoding=True), "jpeg_encoding must be false"),
    "id attribute": (lambda p: edit_h5(p, lambda fh: fh["episode_3"].attrs.__setitem__("id", 9)),
                     "episode_3: attribute id is 9, must be 3"),
    "env_spec not JSON": (lambda p: edit_meta(p, env_spec="{"), "env_spec is not a Gymnasium EnvSpec as JSON"),
    "env_spec of other sim": (lambda p: edit_meta(p, env_spec=spec_with(p, sim={"max_steps": 99})),
                              "env_spec's sim settings differ from sim_config"),
    "env_spec of other worlds": (lambda p: edit_meta(p, env_spec=spec_with(p, world_names=["corridor"])),
                                 "env_spec's world_names differ from the metadata's worlds"),
    "made by minari.combine_datasets": (lambda p: edit_meta(p, format=None, combined_datasets=["a/b-v0", "a/c-v0"]),
                                        "join the datasets with 'autosearch dataset merge a/b-v0 a/c-v0 --out"),
}


def spec_with(path, **kwargs):
    """The dataset's env_spec JSON with ``kwargs`` replaced."""
    spec = json.loads(json.loads((path / "data/metadata.json").read_text())["env_spec"])
    spec["kwargs"].update(kwargs)
    return json.dumps(spec)


def test_a_dataset_from_before_env_spec_is_valid(cfe_copy):
    edit_meta(cfe_copy, env_spec=None)
    report = validate(cfe_copy)
    assert report.ok and report.episodes == 6


def test_good_dataset_is_valid(cfe_dataset):
    before = tree_digest(cfe_dataset)
    report = validate(cfe_dataset)
    assert report.ok and report.notes == [] and report.episodes == 6 and report.steps == 120
    r = runner.invoke(app, ["dataset", "validate", str(cfe_dataset)])
    assert r.exit_code == 0 and "valid, 6 episodes, 120 transitions" in r.stdout
    assert tree_digest(cfe_dataset) == before


@pytest.mark.parametrize("kind", list(BROKEN))
def test_each_broken_kind_is_one_line(cfe_copy, kind):
    breaker, text = BROKEN[kind]
    breaker(cfe_copy)
    before = tree_digest(cfe_copy)
    report = validate(cfe_copy)
    assert len(report.problems) == 1, report.problems
    assert text in report.problems[0], report.problems[0]
    assert "\n" not in report.problems[0]
    r = runner.invoke(app, ["dataset", "validate", str(cfe_copy)])
    assert r.exit_code == 1
    problems = [l for l in r.stdout.splitlines() if l.startswith("problem:")]
    assert len(problems) == 1 and text in problems[0]
    assert r.stderr.strip().startswith("error:") and "1 problem(s)" in r.stderr and "Traceback" not in r.output
    assert tree_digest(cfe_copy) == before  # validating modified nothing


def test_not_a_dataset_folder(tmp_path):
    for path, text in ((tmp_path, "is not a dataset folder"), (tmp_path / "nowhere", "not found"),
                       (tmp_path / "f.txt", "is a file, not a dataset folder")):
        if path.name == "f.txt":
            path.write_text("x")
        report = validate(path)
        assert len(report.problems) == 1 and text in report.problems[0]
        assert runner.invoke(app, ["dataset", "validate", str(path)]).exit_code == 1


def test_half_written_part_file(bank_file, tmp_path):
    """An interrupted (not consolidated) dataset whose part file was cut short."""
    from tests.dataset.conftest import config
    from toolkit.dataset.collect import collect
    from toolkit.worldgen.bank import WorldBank

    cfg = config(bank_file, episodes=4, envs=2)
    collect(cfg, WorldBank.load(bank_file), tmp_path / "p-v0", argv=[], consolidate=False)
    parts = sorted((tmp_path / "p-v0/data/parts").iterdir())
    assert len(parts) == 2  # two flushes of two episodes
    assert validate(tmp_path / "p-v0").ok
    data = parts[1].read_bytes()
    parts[1].write_bytes(data[: len(data) // 3])
    report = validate(tmp_path / "p-v0")
    assert report.problems == ["episode_2 cannot be opened: its part file is missing, truncated or half-written",
                               "episode_3 cannot be opened: its part file is missing, truncated or half-written"]
    with RolloutReader(tmp_path / "p-v0") as r:
        assert len(r.episode(1).rewards) == 20  # the intact part still reads
        with pytest.raises(AutosearchError, match="episode_2 cannot be opened"):
            r.episode(2)


def test_readers_report_broken_files_in_one_line(cfe_copy):
    truncate(cfe_copy)
    with pytest.raises(AutosearchError, match="not a readable HDF5 file") as exc:
        RolloutReader(cfe_copy).episode(0)
    assert "\n" not in str(exc.value)
    shutil.rmtree(cfe_copy / "data")
    with pytest.raises(AutosearchError, match="not a dataset folder"):
        RolloutReader(cfe_copy)


def test_reader_names_a_missing_array(cfe_copy):
    edit_h5(cfe_copy, lambda fh: fh.__delitem__("episode_1/actions"))
    with RolloutReader(cfe_copy) as r:
        r.episode(0)
        with pytest.raises(AutosearchError, match="episode_1 of .* has no 'actions'"):
            r.episode(1)
