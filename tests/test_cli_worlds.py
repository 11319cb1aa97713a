"""The world commands end to end: outputs, and bad input as one line with exit 1."""

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from cli import app
from tests.conftest import REPO
from toolkit.provenance import file_sha256
from toolkit.worldgen.bank import WorldBank

runner = CliRunner()


def run(*args):
    result = runner.invoke(app, [str(a) for a in args])
    return result


def one_line_error(result, pattern):
    assert result.exit_code == 1, result.output
    lines = [l for l in result.stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), result.stderr
    assert pattern in lines[0], lines[0]
    assert "Traceback" not in result.output


def test_import_yaml_then_list_and_preview(shared_dir, tmp_path):
    bank = tmp_path / "maps.h5"
    r = run("import-world", shared_dir / "maps/nav2_depot/depot.yaml", "--out", bank)
    assert r.exit_code == 0, r.output
    assert "30.2 x 15.4 m at 0.05 m" in r.stdout  # its own 604 x 307 pixels of 0.05 m
    assert "warning" not in r.stdout
    r = run("import-world", shared_dir / "maps/nav2_depot/depot.yaml", "--out", bank, "--resolution", "0.5", "--force")
    assert r.exit_code == 0 and "30.5 x 15.5 m at 0.5 m" in r.stdout, r.output
    r = run("import-world", shared_dir / "maps/explorebench/loop.yaml", "--out", bank, "--append", "--resolution", "0.1")
    assert r.exit_code == 0, r.output
    r = run("worlds", bank, "--preview", tmp_path / "prev")
    assert r.exit_code == 0, r.output
    assert "depot" in r.stdout and "loop" in r.stdout and "25.0 x 25.0" in r.stdout
    assert sorted(p.name for p in (tmp_path / "prev").iterdir()) == ["contact_sheet.png", "depot.png", "loop.png"]


def test_import_plain_image_needs_resolution(tmp_path):
    px = np.full((20, 20), 255, np.uint8)
    px[0, :] = px[-1, :] = px[:, 0] = px[:, -1] = 0
    Image.fromarray(px).save(tmp_path / "p.png")
    one_line_error(run("import-world", tmp_path / "p.png", "--out", tmp_path / "b.h5"), "--resolution")
    assert not (tmp_path / "b.h5").exists()
    r = run("import-world", tmp_path / "p.png", "--resolution", "0.2", "--out", tmp_path / "b.h5")
    assert r.exit_code == 0 and WorldBank.load(tmp_path / "b.h5")[0].resolution == 0.2


def test_bad_inputs_leave_no_output(shared_dir, tmp_path):
    out = tmp_path / "o.h5"
    one_line_error(run("import-world", tmp_path / "missing.yaml", "--out", out), "not found")
    (tmp_path / "afile").write_text("x")
    one_line_error(run("import-world", shared_dir / "maps/nav2_depot/depot.yaml", "--out", tmp_path / "afile" / "o.h5"),
                   "is a file, not a folder")
    (tmp_path / "bad.yaml").write_text("image: x.pgm\nresolution: 0.05\n")
    one_line_error(run("import-world", tmp_path / "bad.yaml", "--out", out), "lacks the key(s) origin")
    one_line_error(run("import-world", tmp_path / "a.txt", "--out", out), "not found")
    (tmp_path / "a.txt").write_text("x")
    one_line_error(run("import-world", tmp_path / "a.txt", "--out", out), "cannot import")
    one_line_error(run("worlds", tmp_path / "a.txt"), "not a readable HDF5")
    assert not out.exists()


def test_existing_output_is_kept_and_failed_append_keeps_bank(shared_dir, tmp_path):
    bank = tmp_path / "b.h5"
    assert run("import-world", shared_dir / "maps/nav2_depot/depot.yaml", "--out", bank).exit_code == 0
    before = file_sha256(bank)
    one_line_error(run("import-world", shared_dir / "maps/nav2_depot/depot.yaml", "--out", bank), "already exists")
    # Same name again: refused, bank unchanged.
    one_line_error(run("import-world", shared_dir / "maps/nav2_depot/depot.yaml", "--out", bank, "--append"), "already in the bank")
    (tmp_path / "bad.yaml").write_text("image: x.pgm\n")
    one_line_error(run("import-world", tmp_path / "bad.yaml", "--out", bank, "--append"), "lacks the key")
    assert file_sha256(bank) == before
    assert [p.name for p in tmp_path.iterdir() if p.suffix == ".tmp"] == []


def test_console_script_prints_one_line_without_traceback(tmp_path):
    exe = REPO / ".venv" / "bin" / "autosearch"
    cmd = [str(exe)] if exe.exists() else [sys.executable, str(REPO / "cli.py")]
    p = subprocess.run(cmd + ["worlds", str(tmp_path / "none.h5")], capture_output=True, text=True)
    assert p.returncode == 1
    assert p.stderr.count("\n") == 1 and "not found" in p.stderr and "Traceback" not in p.stderr


def test_gen_worlds_same_arguments_same_bytes(tmp_path):
    args = ["gen-worlds", "--kind", "mixed", "--count", "3", "--seed", "4", "--difficulty", "0.2..0.8", "--size", "60"]
    for name in ("a.h5", "b.h5"):
        r = run(*args, "--out", tmp_path / name)
        assert r.exit_code == 0, r.output
    assert file_sha256(tmp_path / "a.h5") == file_sha256(tmp_path / "b.h5")
    bank = WorldBank.load(tmp_path / "a.h5")
    assert [w.kind for w in bank] == ["tunnel", "urban", "tunnel"]
    assert [w.difficulty for w in bank] == [0.2, 0.5, 0.8]
    assert all(w.size_m == (60.0, 60.0) for w in bank)
    r = run(*args, "--seed", "5", "--out", tmp_path / "c.h5", "--preview", tmp_path / "p")
    assert r.exit_code == 0 and file_sha256(tmp_path / "c.h5") != file_sha256(tmp_path / "a.h5")
    assert len(list((tmp_path / "p").glob("*.png"))) == 4  # three worlds and a contact sheet


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--kind", "forest"], "unknown world kind"),
        (["--difficulty", "0.8..0.2"], "LO <= HI"),
        (["--difficulty", "easy"], "not LO..HI"),
        (["--count", "0"], "at least 1"),
        (["--size", "1000"], "300"),
    ],
)
def test_gen_worlds_bad_options(tmp_path, extra, message):
    one_line_error(run("gen-worlds", "--out", tmp_path / "x.h5", *extra), message)
    assert not (tmp_path / "x.h5").exists()


def test_import_warns_when_the_start_reaches_under_half_the_free_area(tmp_path):
    from tests.worldgen.test_rosmap import pocket_and_hall, write_map

    y = write_map(tmp_path, pocket_and_hall(), res=0.1)
    r = run("import-world", y, "--out", tmp_path / "a.h5")
    assert r.exit_code == 0 and "reachable 32.4 m²" in r.stdout and "warning" not in r.stdout, r.output
    r = run("import-world", y, "--out", tmp_path / "b.h5", "--start", "1,1")  # the pocket: the user's choice
    assert r.exit_code == 0, r.output
    assert "reachable 2.3 m²" in r.stdout and "warning: the robot reaches 2.3 m² of 34.7 m² free (6 %)" in r.stdout
    assert WorldBank.load(tmp_path / "b.h5")[0].start == (1.0, 1.0, 0.0)
