"""Datasets under hostile conditions: a replacing collection interrupted, a
full disk, merges and exports of damaged sources, links that leave the dataset, the
state of a killed collection, and resuming one."""

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import h5py
import pytest
from typer.testing import CliRunner

import toolkit.dataset.collect as collect_module
import toolkit.h5file as h5file
from cli import app
from tests.conftest import REPO
from tests.dataset.conftest import collect_to, config
from tests.dataset.helpers import assert_episode_equal, read_all, tree_digest
from tests.test_cli_worlds import one_line_error
from toolkit.dataset.collect import collect
from toolkit.dataset.reader import RolloutReader
from toolkit.dataset.validate import validate
from toolkit.errors import AutosearchError
from toolkit.frontier.guide import GuideConfig
from toolkit.worldgen.bank import WorldBank

runner = CliRunner()


def _interrupt_after(monkeypatch, flushes: int):
    """Make the writer raise KeyboardInterrupt (Ctrl-C) after ``flushes`` flushes."""
    from toolkit.dataset.writer import DatasetWriter

    real = DatasetWriter.add
    calls = {"n": 0}

    def add(self, episodes):
        if calls["n"] == flushes:
            raise KeyboardInterrupt
        calls["n"] += 1
        return real(self, episodes)

    monkeypatch.setattr(DatasetWriter, "add", add)


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


# --- 2: collect --force replaces only a complete dataset ---------------------------------------
def test_interrupted_force_collection_keeps_the_old_dataset(bank_file, tmp_path, monkeypatch):
    old = collect_to(tmp_path / "d-v0", bank_file, episodes=2, envs=2).path
    before = tree_digest(old)
    _interrupt_after(monkeypatch, 1)
    with pytest.raises(KeyboardInterrupt) as exc:
        collect(config(bank_file, episodes=6, envs=2, seed=9), WorldBank.load(bank_file), old, force=True, argv=[])
    assert "was left as it was" in exc.value.__notes__[-1]
    assert tree_digest(old) == before  # every byte of the old dataset, untouched
    assert _leftovers(tmp_path) == []  # the partial new one is gone
    # the CLI says so in one line and exits 130
    r = runner.invoke(app, ["collect", "--method", "random", "--worlds", str(bank_file), "--episodes", "6",
                            "--envs", "2", "--max-steps", "5", "--out", str(old), "--force"])
    assert r.exit_code == 130 and "was left as it was" in r.stderr, r.output
    assert tree_digest(old) == before
    monkeypatch.undo()
    # completed, it replaces the old one
    collect(config(bank_file, episodes=3, envs=2, seed=9), WorldBank.load(bank_file), old, force=True, argv=[])
    assert validate(old).ok and validate(old).episodes == 3 and _leftovers(tmp_path) == []


# --- 3: merge checks every episode it copies -----------------------------------------------------
def test_merge_refuses_mismatched_lengths(cfe_dataset, random_dataset, tmp_path):
    bad = tmp_path / "bad-v0"
    shutil.copytree(random_dataset, bad)
    with h5py.File(bad / "data/main_data.hdf5", "r+") as fh:
        g = fh["episode_1"]
        r = g["rewards"][()]
        del g["rewards"]
        g.create_dataset("rewards", data=r[:-1])
    with pytest.raises(AutosearchError, match=r"cannot merge .*bad-v0.*episode_1/rewards has shape"):
        from toolkit.dataset.merge import merge_datasets
        merge_datasets([cfe_dataset, bad], tmp_path / "m-v0")
    r = runner.invoke(app, ["dataset", "merge", str(cfe_dataset), str(bad), "--out", str(tmp_path / "m-v0")])
    one_line_error(r, "episode_1/rewards has shape")
    assert not (tmp_path / "m-v0").exists() and _leftovers(tmp_path) == []


def test_merge_refuses_a_corrupt_chunk(cfe_dataset, random_dataset, tmp_path):
    bad = tmp_path / "bad-v0"
    shutil.copytree(random_dataset, bad)
    path = bad / "data/main_data.hdf5"
    with h5py.File(path, "r") as fh:
        info = fh["episode_2/observations/lidar"].id.get_chunk_info(0)
    data = bytearray(path.read_bytes())
    for i in range(info.byte_offset + 8, info.byte_offset + 24):
        data[i] ^= 0xFF  # the chunk's Fletcher-32 checksum no longer matches
    path.write_bytes(bytes(data))
    r = runner.invoke(app, ["dataset", "merge", str(cfe_dataset), str(bad), "--out", str(tmp_path / "m-v0")])
    one_line_error(r, "episode_2/observations/lidar: unreadable")
    assert not (tmp_path / "m-v0").exists()


# --- 4: a full disk ------------------------------------------------------------------------------
def _full_disk_after(monkeypatch, writes: int):
    """Plain file writes (how every HDF5 image reaches the disk) fail with ENOSPC after
    ``writes`` of them, as a file system that fills up would."""
    real = open
    count = {"n": 0}

    def fake_open(path, mode="r", *a, **kw):
        if "w" in mode:
            count["n"] += 1
            if count["n"] > writes:
                raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, mode, *a, **kw)

    monkeypatch.setattr(h5file, "open", fake_open, raising=False)


def test_full_disk_during_collect_is_one_line_and_keeps_committed_episodes(bank_file, tmp_path, monkeypatch):
    out = tmp_path / "full-v0"
    monkeypatch.setattr(collect_module, "FLUSH_SPACING", 0.0)  # one flush per batch of finished episodes
    # writes: main at start, then per flush a part and a new main; fail in the third flush
    _full_disk_after(monkeypatch, 1 + 2 * 2)
    r = runner.invoke(app, ["collect", "--method", "random", "--worlds", str(bank_file), "--episodes", "6",
                            "--envs", "2", "--max-steps", "5", "--out", str(out)])
    one_line_error(r, "No space left on device")
    monkeypatch.undo()
    report = validate(out)
    assert report.ok and 2 <= report.episodes <= 4, report.problems  # two flushes
    assert f"its {report.episodes} committed episode(s) are kept" in r.stderr and "--resume" in r.stderr
    temps = [p for p in out.rglob("*") if p.name.startswith(".")]
    assert temps == []
    # and the collection continues once there is room again
    r = runner.invoke(app, ["collect", "--method", "random", "--worlds", str(bank_file), "--episodes", "6",
                            "--envs", "2", "--max-steps", "5", "--out", str(out), "--resume"])
    assert r.exit_code == 0, r.output
    # 6 per world of the two
    assert validate(out).ok and validate(out).episodes == 12 and validate(out).complete


def test_full_disk_while_replacing_leaves_the_old_dataset(bank_file, tmp_path, monkeypatch):
    old = collect_to(tmp_path / "d-v0", bank_file, episodes=2, envs=2).path
    before = tree_digest(old)
    _full_disk_after(monkeypatch, 2)
    with pytest.raises(AutosearchError, match="No space left on device.*left as it was"):
        collect(config(bank_file, episodes=6, envs=2), WorldBank.load(bank_file), old, force=True, argv=[])
    assert tree_digest(old) == before and _leftovers(tmp_path) == []


def test_full_disk_while_consolidating(bank_file, tmp_path, monkeypatch):
    """The final copy into one file fails: every episode stays committed as parts."""
    from toolkit.dataset import writer as writer_module

    real = writer_module.consolidate_links

    def failing(*a, **kw):
        _full_disk_after(monkeypatch, 0)
        try:
            return real(*a, **kw)
        finally:
            monkeypatch.setattr(h5file, "open", open, raising=False)

    monkeypatch.setattr(writer_module, "consolidate_links", failing)
    with pytest.raises(AutosearchError, match="No space left on device.*6 committed episode"):
        collect_to(tmp_path / "c-v0", bank_file, episodes=6, envs=3)
    report = validate(tmp_path / "c-v0")
    assert report.ok and report.episodes == 6 and report.complete is False
    assert [p for p in (tmp_path / "c-v0").rglob("*") if p.name.startswith(".")] == []


@pytest.mark.slow
def test_full_tmpfs_during_collect(bank_file, tmp_path):
    """A real file system that fills up (a 600 kB tmpfs; needs root and mount)."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=600k", "tmpfs", str(mnt)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        out = mnt / "full-v0"
        p = subprocess.run([sys.executable, "cli.py", "collect", "--method", "camera-frontier", "--worlds",
                            str(bank_file), "--episodes", "200", "--envs", "2", "--max-steps", "200", "--out", str(out)],
                           cwd=REPO, capture_output=True, text=True, env=dict(os.environ, OMP_NUM_THREADS="1"))
        assert p.returncode == 1, p.stderr[-2000:]
        lines = [line for line in p.stderr.splitlines() if line.startswith("error:")]
        assert len(lines) == 1 and "No space left on device" in lines[0], p.stderr[-2000:]
        assert "Traceback" not in p.stderr
        report = validate(out)
        assert report.ok and report.episodes > 0
        assert [q for q in out.rglob("*") if q.name.startswith(".")] == []
    finally:
        subprocess.run(["umount", "-l", str(mnt)])


# --- 10: links must stay inside the dataset -------------------------------------------------------
@pytest.mark.parametrize("how", ["absolute", "relative"])
def test_links_outside_the_dataset_are_problems(cfe_dataset, random_dataset, tmp_path, how):
    ds = tmp_path / "ds-v0"
    shutil.copytree(cfe_dataset, ds)
    other = tmp_path / "other-v0"
    shutil.copytree(random_dataset, other)
    main = ds / "data/main_data.hdf5"
    (ds / "data/parts").mkdir()
    os.replace(main, ds / "data/parts/part_000000.h5")  # the real data, now a local part
    # e.g. copied from a machine whose main file linked elsewhere: every link leaves the dataset
    target = str(other / "data/main_data.hdf5") if how == "absolute" else "../../other-v0/data/main_data.hdf5"
    with h5py.File(main, "w") as fh:
        for k in range(6):
            fh[f"episode_{k}"] = h5py.ExternalLink(target, f"/episode_{k}")
    report = validate(ds)
    assert any("episode_0 links to" in p and "outside the dataset" in p for p in report.problems), report.problems
    assert any("part_000000.h5 is not referenced" in n and "keep it" in n for n in report.notes), report.notes
    # the local part holds episode 0's real copy: never "safe to delete" while a link leaves
    assert not any("safe to delete" in n and "part_000000" in n for n in report.notes), report.notes
    r = runner.invoke(app, ["dataset", "validate", str(ds)])
    assert r.exit_code == 1 and "outside the dataset" in r.stdout
    with RolloutReader(ds) as rd, pytest.raises(AutosearchError, match="outside the dataset's parts/"):
        rd.episode(0)


# --- 13a: export of mismatched lengths ---------------------------------------------------------
def test_export_of_mismatched_lengths_names_the_array(cfe_copy, tmp_path):
    with h5py.File(cfe_copy / "data/main_data.hdf5", "r+") as fh:
        g = fh["episode_1"]
        lidar = g["observations/lidar"][()]
        del g["observations/lidar"]
        g.create_dataset("observations/lidar", data=lidar[:-2])
    r = runner.invoke(app, ["dataset", "export", str(cfe_copy), "--out", str(tmp_path / "x.h5")])
    one_line_error(r, "episode_1/observations/lidar")
    assert not (tmp_path / "x.h5").exists() and _leftovers(tmp_path) == []


# --- 15d, 15e: a killed collection says so --------------------------------------------------------
def test_incomplete_dataset_is_reported(bank_file, tmp_path, monkeypatch):
    _interrupt_after(monkeypatch, 1)
    with pytest.raises(KeyboardInterrupt):
        collect_to(tmp_path / "k-v0", bank_file, episodes=6, envs=2)
    r = runner.invoke(app, ["dataset", "validate", str(tmp_path / "k-v0")])
    assert r.exit_code == 0 and "valid, incomplete (2 of 6 episodes" in r.stdout, r.output


def test_info_json_is_strict_json_without_episodes(bank_file, tmp_path, monkeypatch):
    _interrupt_after(monkeypatch, 0)  # killed before its first episode was written
    with pytest.raises(KeyboardInterrupt):
        collect_to(tmp_path / "e-v0", bank_file, episodes=4, envs=2)
    r = runner.invoke(app, ["dataset", "info", str(tmp_path / "e-v0"), "--json"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout, parse_constant=lambda c: pytest.fail(f"bare {c} in JSON"))
    assert info["episodes"] == 0 and info["speed_mean"] is None


# --- resume -------------------------------------------------------------------------------------------
def test_resume_equals_an_uninterrupted_run(bank_file, tmp_path, monkeypatch):
    clean = read_all(collect_to(tmp_path / "clean-v0", bank_file, episodes=9, envs=2).path)
    monkeypatch.setattr(collect_module, "FLUSH_SPACING", 0.0)
    _interrupt_after(monkeypatch, 2)
    with pytest.raises(KeyboardInterrupt) as exc:
        collect_to(tmp_path / "r-v0", bank_file, episodes=9, envs=2)
    committed = validate(tmp_path / "r-v0").episodes
    assert f"{committed} of 9 episodes are in" in exc.value.__notes__[-1] and "--resume" in exc.value.__notes__[-1]
    monkeypatch.undo()
    assert 2 <= committed < 9
    cfg = config(bank_file, episodes=9, envs=3)  # envs may differ: they do not change the episodes
    result = collect(cfg, WorldBank.load(bank_file), tmp_path / "r-v0", resume=True, argv=["resume"])
    assert result.resumed_from == committed and result.episodes == 9
    resumed = read_all(tmp_path / "r-v0")
    assert len(resumed) == len(clean) == 9
    for a, b in zip(resumed, clean):
        assert_episode_equal(a, b)
    meta = json.loads((tmp_path / "r-v0/data/metadata.json").read_text())
    assert meta["collection"]["complete"] is True and meta["collection"]["resumed"][0]["committed_before"] == committed
    assert not (tmp_path / "r-v0/data/parts").exists()


def test_resume_refusals(bank_file, cfe_dataset, tmp_path):
    with pytest.raises(AutosearchError, match="not both"):
        collect(config(bank_file), WorldBank.load(bank_file), tmp_path / "x-v0", force=True, resume=True)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine/thesis.tex").write_text("precious")
    with pytest.raises(AutosearchError, match="not a dataset folder"):
        collect(config(bank_file), WorldBank.load(bank_file), tmp_path / "mine", resume=True)
    copy = tmp_path / "c-v0"
    shutil.copytree(cfe_dataset, copy)
    with pytest.raises(AutosearchError, match=r"cannot resume .*settings differ: seed=3 \(dataset\) vs 4"):
        collect(config(bank_file, seed=4), WorldBank.load(bank_file), copy, resume=True)
    # a complete dataset: nothing left to do, and nothing changes in it
    before = tree_digest(copy)
    result = collect(config(bank_file), WorldBank.load(bank_file), copy, resume=True)
    assert result.steps == 0 and result.episodes == 6 and result.resumed_from == 6
    assert tree_digest(copy) == before
    # collected before the fallback settings, experts and guides existed: the defaults,
    # no expert, no guide
    meta_file = copy / "data" / "metadata.json"
    meta = json.loads(meta_file.read_text())
    for key in ("fallback", "expert", "guide"):
        del meta["collection"]["config"][key]
    meta_file.write_text(json.dumps(meta))
    assert collect(config(bank_file), WorldBank.load(bank_file), copy, resume=True).resumed_from == 6
    with pytest.raises(AutosearchError, match=r"settings differ: expert=None \(dataset\) vs 'camera-frontier'"):
        collect(config(bank_file, expert="camera-frontier"), WorldBank.load(bank_file), copy, resume=True)
    with pytest.raises(AutosearchError, match=r"settings differ: guide=\{'method': 'none'.*\(dataset\) vs "
                                              r"\{'method': 'camera-frontier'"):
        collect(config(bank_file, guide=GuideConfig(method="camera-frontier")), WorldBank.load(bank_file), copy,
                resume=True)


def test_resume_of_a_dataset_guided_before_the_clearance_existed(bank_file, tmp_path):
    # its guide had the planners' clearance (0.02): resuming with it is accepted (the
    # dataset is complete: nothing to add), with the new default (0.3) refused; an
    # unguided one from then resumes without a guide
    path = tmp_path / "g-v0"
    collect_to(path, bank_file, guide=GuideConfig(method="camera-frontier"))
    meta_file = path / "data" / "metadata.json"
    meta = json.loads(meta_file.read_text())
    del meta["collection"]["config"]["guide"]["clearance"], meta["guide"]["clearance"]
    meta_file.write_text(json.dumps(meta))
    old = GuideConfig(method="camera-frontier", clearance=0.02)
    assert collect(config(bank_file, guide=old), WorldBank.load(bank_file), path, resume=True).resumed_from == 6
    with pytest.raises(AutosearchError, match=r"settings differ: guide=\{'method': 'camera-frontier'.*'clearance': 0.02\} \(dataset\) vs .*'clearance': 0.3\}"):
        collect(config(bank_file, guide=GuideConfig(method="camera-frontier")), WorldBank.load(bank_file), path,
                resume=True)
    plain = tmp_path / "p-v0"
    collect_to(plain, bank_file)
    meta_file = plain / "data" / "metadata.json"
    meta = json.loads(meta_file.read_text())
    del meta["collection"]["config"]["guide"]["clearance"]
    meta_file.write_text(json.dumps(meta))
    assert collect(config(bank_file), WorldBank.load(bank_file), plain, resume=True).resumed_from == 6


def _committed(path) -> int:
    try:
        return json.loads((path / "data" / "metadata.json").read_text())["total_episodes"]
    except (OSError, ValueError, KeyError):
        return 0


@pytest.mark.slow
def test_resume_after_sigkill(bank_file, tmp_path):
    """SIGKILL a collecting process, resume it from the command line: the dataset
    equals an uninterrupted run, episode for episode."""
    out = tmp_path / "k-v0"
    args = [sys.executable, "cli.py", "collect", "--method", "camera-frontier", "--alpha-range", "0.25", "0.75",
            "--worlds", str(bank_file), "--episodes", "150", "--envs", "1", "--seed", "3", "--max-steps", "100",
            "--out", str(out), "--threads", "1"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.Popen(args, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while _committed(out) < 4 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    killed = validate(out)
    assert killed.ok and killed.complete is False and 4 <= killed.episodes < 150
    p = subprocess.run(args + ["--resume"], cwd=REPO, env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-2000:]
    assert f"resumed {out}: {killed.episodes} episodes were committed" in p.stdout
    from toolkit.sim.config import SimConfig

    cfg = config(bank_file, episodes=150, envs=4, seed=3, sim=SimConfig(max_steps=100))
    clean = read_all(collect(cfg, WorldBank.load(bank_file), tmp_path / "clean-v0", argv=[]).path)
    resumed = read_all(out)
    assert len(resumed) == 150
    for a, b in zip(resumed, clean):
        assert_episode_equal(a, b)
    assert list(out.rglob(".*")) == []
