"""toolkit.rundir.atomic_files: the files of one output are written together or not at
all, and a failure never deletes what the user had."""

import os

import pytest

from toolkit.rundir import atomic_files


def names(folder):
    return sorted(p.name for p in folder.iterdir())


def test_all_files_replace_together(tmp_path):
    a, b, c = tmp_path / "a.png", tmp_path / "a.pdf", tmp_path / "a.json"
    a.write_text("old a")
    b.write_text("old b")
    with atomic_files([a, b, c]) as tmp:
        assert set(tmp) == {a, b, c} and all(t.parent == tmp_path and t.name.startswith(".") for t in tmp.values())
        assert a.read_text() == "old a"  # nothing changes before the block ends
        for path, t in tmp.items():
            t.write_text(f"new {path.suffix}")
    assert (a.read_text(), b.read_text(), c.read_text()) == ("new .png", "new .pdf", "new .json")
    assert names(tmp_path) == ["a.json", "a.pdf", "a.png"]  # no temporaries, no kept copies


def test_an_error_in_the_block_leaves_every_file_as_it_was(tmp_path):
    a, b = tmp_path / "r.md", tmp_path / "r_fig.png"
    a.write_text("my report")
    with pytest.raises(RuntimeError, match="drawing failed"):
        with atomic_files([b, a]) as tmp:
            tmp[b].write_text("half a figure")
            raise RuntimeError("drawing failed")
    assert a.read_text() == "my report" and names(tmp_path) == ["r.md"]


def test_a_failed_rename_puts_back_what_was_swapped(tmp_path, monkeypatch):
    a, b, c = tmp_path / "x.png", tmp_path / "x.pdf", tmp_path / "x.json"
    a.write_text("old a")
    c.write_text("old c")
    real, calls = os.replace, []

    def failing(src, dst):
        calls.append(dst)
        if len(calls) == 3:  # a and b are in place; c's rename fails
            raise OSError(28, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(os, "replace", failing)
    with pytest.raises(OSError):
        with atomic_files([a, b, c]) as tmp:
            for path, t in tmp.items():
                t.write_text("new")
    monkeypatch.setattr(os, "replace", real)
    # a is its old self again, b (new to the folder) is gone, c was never touched
    assert a.read_text() == "old a" and c.read_text() == "old c" and names(tmp_path) == ["x.json", "x.png"]


def test_one_file_and_refusals(tmp_path):
    f = tmp_path / "one.txt"
    with atomic_files([f]) as tmp:
        tmp[f].write_text("x")
    assert f.read_text() == "x" and names(tmp_path) == ["one.txt"]
    with pytest.raises(ValueError, match="given twice"):
        with atomic_files([f, tmp_path / "." / "one.txt"]):
            pass
    assert f.read_text() == "x"
