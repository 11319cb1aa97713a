"""Output folders and files: every refusal before work starts, atomic replacement,
repair of an interrupted swap, and reading run folders back."""

import contextlib
import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from toolkit.errors import AutosearchError
from toolkit.evaluate.rundir import write_curves
from toolkit.rundir import (RUN_FORMAT, building, check_output, is_run, output_dir, owned, read_run, recover_swap,
                            truncate_episodes, write_episodes, write_manifest)

_HOLD = """
import sys, time
from toolkit.rundir import owned
with owned(sys.argv[1]):
    print("held", flush=True)
    time.sleep(120)
"""


@contextlib.contextmanager
def held_elsewhere(path):
    """``path`` owned by another process (as a second command would find it); yields its
    pid, and kills it with SIGKILL at the end (so a lock that outlived it would show)."""
    proc = subprocess.Popen([sys.executable, "-c", _HOLD, str(path), "--out", str(path)], stdout=subprocess.PIPE,
                            text=True, cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    try:
        assert proc.stdout.readline().strip() == "held"
        yield proc.pid
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()


def test_an_output_has_one_owner_and_no_stale_lock(tmp_path):
    out = tmp_path / "run"
    with held_elsewhere(out) as pid:
        with pytest.raises(AutosearchError, match=rf"run folder '.*run' is being written by another command \(pid "
                                                  rf"{pid}: -c .*--out .*run\): wait for it to end"):
            with owned(out):
                pass
    # killed with SIGKILL, its lock went with it: the next writer takes the folder
    assert (tmp_path / ".run.lock").exists()
    with owned(out) as path:
        assert path == out
        with pytest.raises(AutosearchError, match=rf"being written by another command \(pid {os.getpid()}:"):
            with owned(out):  # a second writer in the same process is refused as well
                pass
    assert list(tmp_path.iterdir()) == []  # a normal exit leaves no lock file


def test_building_swaps_in_only_what_has_something_to_keep(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "old.txt").write_text("old")
    with pytest.raises(KeyboardInterrupt):  # a replacement interrupted: discarded, the old run stays
        with building(run) as b:
            assert b.replacing and b.folder != run
            (b.folder / "new.txt").write_text("new")
            raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"] and (run / "old.txt").read_text() == "old"
    with building(run) as b:  # a replacement that ends without keep(): discarded
        (b.folder / "new.txt").write_text("new")
    assert sorted(p.name for p in run.iterdir()) == ["old.txt"]
    with building(run) as b:
        (b.folder / "new.txt").write_text("new")
        b.keep()
    assert sorted(p.name for p in run.iterdir()) == ["new.txt"] and sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    # a new output is written in place; without keep() it goes, with it it stays
    with pytest.raises(RuntimeError):
        with building(tmp_path / "new") as b:
            assert b.folder == tmp_path / "new" and not b.replacing
            (b.folder / "x").write_text("x")
            raise RuntimeError
    assert not (tmp_path / "new").exists()
    with pytest.raises(RuntimeError):
        with building(tmp_path / "new") as b:
            (b.folder / "x").write_text("x")
            b.keep()
            raise RuntimeError
    assert (tmp_path / "new" / "x").read_text() == "x"


def test_truncate_episodes_keeps_the_counted_rows(tmp_path):
    path = tmp_path / "episodes.csv"
    path.write_text("a,b\n1,2\n3,4\n5,")  # a part-written last row
    truncate_episodes(path, 2)
    assert path.read_text() == "a,b\n1,2\n3,4\n"
    truncate_episodes(path, 1)
    assert path.read_text() == "a,b\n1,2\n"


def test_refusals(tmp_path):
    (tmp_path / "file.txt").write_text("x")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "thesis.tex").write_text("precious")
    (tmp_path / "empty").mkdir()
    with pytest.raises(AutosearchError, match="file.txt' is a file, not a folder"):
        check_output(tmp_path / "file.txt" / "sub" / "run")
    with pytest.raises(AutosearchError, match="is a file, not a run folder"):
        check_output(tmp_path / "file.txt", what="run folder", force=True)
    with pytest.raises(AutosearchError, match="is a folder: give --out a file name"):
        check_output(tmp_path / "full", folder=False)
    with pytest.raises(AutosearchError, match="already exists: choose another --out or pass --force"):
        check_output(tmp_path / "full")
    with pytest.raises(AutosearchError, match="is not a run folder: refusing to replace it"):
        check_output(tmp_path / "full", force=True, replaceable=is_run, what="run folder")
    assert check_output(tmp_path / "empty") == tmp_path / "empty"  # an empty folder is free
    assert check_output(tmp_path / "file.txt", folder=False, append=True) == tmp_path / "file.txt"
    assert (tmp_path / "full" / "thesis.tex").read_text() == "precious"


def test_missing_parent_folders_are_created_once_every_check_passed(tmp_path):
    # as mkdir -p: --out runs/a/b works in a folder without runs/
    assert check_output(tmp_path / "runs" / "a" / "b") == tmp_path / "runs" / "a" / "b"
    assert (tmp_path / "runs" / "a").is_dir() and not (tmp_path / "runs" / "a" / "b").exists()
    # a refused output creates nothing
    src = tmp_path / "in"
    src.mkdir()
    with pytest.raises(AutosearchError, match="lies inside the input"):
        check_output(src / "new" / "run", inputs=[src])
    assert not (src / "new").exists()
    os.chmod(tmp_path / "runs", 0o555)
    try:
        if not os.access(tmp_path / "runs", os.W_OK):  # root writes anywhere: nothing to refuse then
            with pytest.raises(AutosearchError, match="cannot write into"):
                check_output(tmp_path / "runs" / "x" / "run")
            assert not (tmp_path / "runs" / "x").exists()
    finally:
        os.chmod(tmp_path / "runs", 0o755)


def test_outputs_that_are_inputs_are_refused(tmp_path):
    data = tmp_path / "ds"
    (data / "data").mkdir(parents=True)
    img = tmp_path / "img.png"
    img.write_bytes(b"png")
    with pytest.raises(AutosearchError, match="is the input"):
        check_output(img, folder=False, force=True, inputs=[img])
    with pytest.raises(AutosearchError, match="lies inside the input"):
        check_output(data / "data" / "main_data.hdf5", folder=False, force=True, inputs=[data])
    with pytest.raises(AutosearchError, match="holds the input"):
        check_output(tmp_path, force=True, inputs=[img])
    check_output(tmp_path / "other.h5", folder=False, inputs=[img, None])  # None inputs are skipped


def test_read_only_places_are_refused_before_work(tmp_path, monkeypatch):
    # A read-only mount refuses even root, which CI runs as: stand it in with os.access.
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / "old").mkdir()
    (ro / "old" / "x").write_text("x")
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if str(p).startswith(str(ro)) else real(p, mode))
    with pytest.raises(AutosearchError, match="cannot write into .*read-only"):
        check_output(ro / "run")
    monkeypatch.setattr(os, "access", lambda p, mode: False if str(p) == str(ro / "old") else real(p, mode))
    with pytest.raises(AutosearchError, match="is read-only: cannot replace it"):
        check_output(ro / "old", force=True)


def test_output_dir_replaces_only_when_complete(tmp_path):
    target = tmp_path / "run"
    target.mkdir()
    (target / "old.txt").write_text("old")
    with pytest.raises(RuntimeError):
        with output_dir(target) as tmp:
            (tmp / "new.txt").write_text("half")
            raise RuntimeError("interrupted")
    assert (target / "old.txt").read_text() == "old"
    with output_dir(target) as tmp:
        (tmp / "new.txt").write_text("new")
    assert sorted(p.name for p in target.iterdir()) == ["new.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no temporary or .old folders left


def test_an_interrupted_swap_is_repaired(tmp_path):
    # killed after moving the old output aside, before the new one arrived: restored
    target, old = tmp_path / "run", tmp_path / ".run.old"
    old.mkdir()
    (old / "kept.txt").write_text("mine")
    recover_swap(target)
    assert (target / "kept.txt").read_text() == "mine" and not old.exists()
    # killed after the new one arrived, before the old one was deleted: old one removed
    old.mkdir()
    check_output(target, force=True)
    assert not old.exists() and (target / "kept.txt").exists()


def make_run(folder, rows, curves=None, **manifest):
    folder.mkdir()
    write_manifest(folder, {"kind": "eval", "config": {"method": "random"}, **manifest})
    write_episodes(folder / "episodes.csv", list(rows[0]), rows)
    if curves is not None:
        write_curves(folder / "curves.h5", 0.5, {"searched_m2": curves})
    return folder


def test_read_run_types_columns(tmp_path):
    rows = [{"world": "a", "episode": 0, "searched_m2": 1.5, "alpha": float("nan"), "exhausted": True},
            {"world": "b", "episode": 1, "searched_m2": 2.0, "alpha": 0.25, "exhausted": False}]
    run = read_run(make_run(tmp_path / "r", rows, np.array([[0, 1, 1.5], [0, 2, np.nan]])))
    assert run.kind == "eval" and run.method == "random" and len(run) == 2 and run.dt == 0.5
    c = run.columns
    assert c["world"].tolist() == ["a", "b"] and c["episode"].dtype.kind == "i"
    assert c["searched_m2"].tolist() == [1.5, 2.0] and np.isnan(c["alpha"][0]) and c["alpha"][1] == 0.25
    assert c["exhausted"].dtype == bool and c["exhausted"].tolist() == [True, False]
    assert run.rows()[1]["world"] == "b" and run.curves["searched_m2"].shape == (2, 3)
    assert json.loads((run.path / "manifest.json").read_text())["format"] == RUN_FORMAT


@pytest.mark.parametrize("damage, message", [
    (lambda p: None, "not found"),
    (lambda p: p.write_text("x"), "is a file, not a run folder"),
    (lambda p: p.mkdir(), "has no manifest.json"),
    (lambda p: (p.mkdir(), (p / "manifest.json").write_text("{trunc")), "not valid JSON"),
    (lambda p: (p.mkdir(), (p / "manifest.json").write_text('{"format": "minari"}')), "not an autosearch run folder"),
])
def test_read_run_refuses_what_is_not_a_run(tmp_path, damage, message):
    damage(tmp_path / "r")
    with pytest.raises(AutosearchError, match=message):
        read_run(tmp_path / "r")


def test_read_run_refuses_damaged_tables(tmp_path):
    run = make_run(tmp_path / "r", [{"a": 1, "b": 2}, {"a": 3, "b": 4}], np.zeros((3, 4)))
    with pytest.raises(AutosearchError, match="expected 2 rows"):
        read_run(run)
    (run / "curves.h5").unlink()
    with open(run / "episodes.csv", "a") as fh:
        fh.write("5\n")
    with pytest.raises(AutosearchError, match="row 3 has 1 values for 2 columns"):
        read_run(run)
    (run / "episodes.csv").unlink()
    with pytest.raises(AutosearchError, match="has no episodes.csv"):
        read_run(run)
