"""Worlds under hostile input: numbers that are not finite or out of range
wherever they enter (start, origin, resolution, thresholds, catalog and tile poses),
hand-edited bank indexes, world names, SubT worlds without a .dot graph, concurrent
appends to one bank, and messages that say what to fix."""

import json
import struct
import threading
import time
import zlib

import h5py
import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from cli import app
from tests.test_cli_worlds import one_line_error
from tests.worldgen.test_rosmap import arena, write_map
from tests.worldgen.test_subt import TINY_CATALOG, _write_world
from toolkit.errors import AutosearchError
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.importers import parse_pose
from toolkit.worldgen.rosmap import import_ros_map
from toolkit.worldgen.subt import import_subt
from toolkit.worldgen.world import World, nearest_start

runner = CliRunner()
NAN, INF = float("nan"), float("inf")


def room(name="room", start=(2.0, 2.0, 0.0), **kw):
    g = np.ones((16, 20), np.uint8)
    g[1:-1, 1:-1] = 0
    return World(g, 0.5, (0.0, 0.0), start, name=name, **kw)


def png(path, h=40, w=60):
    px = np.full((h, w), 255, np.uint8)
    px[:2, :] = px[-2:, :] = px[:, :2] = px[:, -2:] = 0
    Image.fromarray(px).save(path)
    return path


# --- 1: every number finite and in range ------------------------------------------------------------
@pytest.mark.parametrize("text", ["1,2,nan", "nan,nan", "inf,1", "1e308,1e308", "1,2,3,4", "a,b"])
def test_start_option_must_be_finite(tmp_path, text):
    png(tmp_path / "room.png")
    r = runner.invoke(app, ["import-world", str(tmp_path / "room.png"), "--resolution", "0.1", "--start", text,
                            "--out", str(tmp_path / "b.h5")])
    one_line_error(r, f"--start {text!r}")
    assert not (tmp_path / "b.h5").exists()
    with pytest.raises(AutosearchError):
        parse_pose(text)


@pytest.mark.parametrize("start", [(NAN, 2.0, 0.0), (2.0, 2.0, NAN), (INF, 1.0, 0.0), (2.0, 2.0, 1e300),
                                   (1e308, 1e308, 0.0), (True, 2.0, 0.0), (2.0, 2.0)])
def test_world_refuses_a_start_that_is_not_finite(start):
    with pytest.raises(AutosearchError, match="start"):
        room(start=start)
    if len(start) == 3:
        with pytest.raises(AutosearchError, match="start"):
            nearest_start(np.zeros((8, 8), np.uint8), 0.5, (0.0, 0.0), *start)


@pytest.mark.parametrize("origin", [(NAN, 0.0), (0.0, INF), (True, False), (1e300, 0.0), (1.0,)])
def test_world_refuses_an_origin_that_is_not_finite(origin):
    g = np.zeros((8, 8), np.uint8)
    with pytest.raises(AutosearchError, match="origin"):
        World(g, 0.5, origin, (2.0, 2.0, 0.0))


@pytest.mark.parametrize("res", [NAN, INF, 0.0, -1.0, 1e-300, 1e6, True])
def test_world_refuses_a_resolution_out_of_range(res):
    with pytest.raises(AutosearchError, match="resolution"):
        World(np.zeros((8, 8), np.uint8), res, (0.0, 0.0), (2.0, 2.0, 0.0))


def _edit_bank(path, world=0, **changes):
    """Change keys of one world's index entry and group metadata, as a hand edit would."""
    with h5py.File(path, "r+") as fh:
        index = json.loads(fh.attrs["index"])
        meta = json.loads(fh[f"worlds/{world:06d}"].attrs["meta"])
        for entry in (index[world], meta):
            for k, v in changes.items():
                if v is KeyError:
                    entry.pop(k, None)
                else:
                    entry[k] = v
        fh.attrs["index"] = json.dumps(index)
        fh[f"worlds/{world:06d}"].attrs["meta"] = json.dumps(meta)


def test_bank_holding_a_nan_start_is_refused_in_one_line(tmp_path):
    bank = tmp_path / "b.h5"
    WorldBank([room("a"), room("b")]).save(bank)
    _edit_bank(bank, 0, start=[NAN, 2.0, 0.0])
    with pytest.raises(AutosearchError, match=r"index entry 0: 'start' must be \[x, y, yaw\]"):
        WorldBank.load(bank)
    for args in (["view", str(bank), "--world", "a", "--steps", "2", "--out", str(tmp_path / "v.png")],
                 ["eval", "--method", "random", "--worlds", str(bank), "--episodes", "1", "--envs", "1",
                  "--max-steps", "2", "--out", str(tmp_path / "run")],
                 ["worlds", str(bank)]):
        one_line_error(runner.invoke(app, args), "'start' must be")
    assert not (tmp_path / "v.png").exists() and not (tmp_path / "run").exists()


@pytest.mark.parametrize("res", ["nan", "inf", "1e-300", "-1", "0"])
def test_image_resolution_out_of_range_says_which_option(tmp_path, res):
    png(tmp_path / "room.png")
    r = runner.invoke(app, ["import-world", str(tmp_path / "room.png"), "--resolution", res,
                            "--out", str(tmp_path / "b.h5")])
    one_line_error(r, "'resolution' must be")
    assert "--resolution" in r.stderr and "fix the YAML" not in r.stderr  # 15: the hint fits the input


@pytest.mark.parametrize("key, value, message", [
    ("resolution", ".nan", "'resolution' must be a finite number"),
    ("resolution", "true", "'resolution' must be a number"),
    ("origin", "[.nan, .inf, 0]", "'origin' [x, y, yaw] must be 3 finite numbers"),
    ("origin", "[true, false]", "'origin' [x, y, yaw] must be 2 finite numbers"),
    ("origin", "[1.0e+300, 0, 0]", "lies more than"),
    ("origin", "hello", "'origin' must be [x, y, yaw], got 'hello'"),
    ("occupied_thresh", "high", "'occupied_thresh' must be a number in [0, 1], got 'high'"),
    ("occupied_thresh", "true", "'occupied_thresh' must be a number in [0, 1], got True"),
    ("free_thresh", ".nan", "'free_thresh' must be a number in [0, 1]"),
    ("negate", "maybe", "'negate' must be 0 or 1, got 'maybe'"),
    ("negate", "2", "'negate' must be 0 or 1, got 2"),
    ("mode", "[1]", "unknown mode [1]"),
    ("image", "[a.pgm]", "'image' must be a file name"),
])
def test_map_yaml_values_are_checked(tmp_path, key, value, message):
    y = write_map(tmp_path, arena())
    text = "\n".join(f"{key}: {value}" if line.startswith(f"{key}:") else line for line in y.read_text().splitlines())
    if f"\n{key}:" not in "\n" + text:
        text += f"\n{key}: {value}"
    y.write_text(text + "\n")
    with pytest.raises(AutosearchError) as exc:
        import_ros_map(y, resolution=None)
    assert message in str(exc.value)
    r = runner.invoke(app, ["import-world", str(y), "--out", str(tmp_path / "b.h5")])
    one_line_error(r, message)
    assert not (tmp_path / "b.h5").exists()


def test_subt_pose_and_catalog_beyond_range(tmp_path):
    sdf = _write_world(tmp_path)
    sdf.write_text(sdf.read_text().replace("<pose>20 0 0", "<pose>1e308 0 0"))
    with pytest.raises(AutosearchError, match="beyond 100000 m"):
        import_subt(sdf)
    sdf = _write_world(tmp_path)
    catalog = json.loads(json.dumps(TINY_CATALOG))
    catalog["tiles"]["Test Corridor"]["connections_xyz_m"][0][0] = 1e308
    (tmp_path / "tile_catalog.json").write_text(json.dumps(catalog))
    r = runner.invoke(app, ["import-world", str(sdf), "--out", str(tmp_path / "b.h5")])
    one_line_error(r, "must lie within 100000 m of the tile origin")
    assert not (tmp_path / "b.h5").exists()


# --- 11: hand-edited bank indexes ----------------------------------------------------------------
@pytest.mark.parametrize("change, message", [
    ({"shape": KeyError}, "index entry 0 lacks 'shape'"),
    ({"name": KeyError}, "index entry 0 lacks 'name'"),
    ({"shape": [0, "x"]}, "'shape' must be [rows, cols]"),
    ({"resolution": "0.5"}, "'resolution' must be a number"),
    ({"name": "roomB"}, "holds two worlds named 'roomB'"),  # 15: not the "--name" hint of import-world
    ({"name": "a\nb"}, "control characters"),
])
def test_hand_edited_index_is_one_line(tmp_path, change, message):
    bank = tmp_path / "b.h5"
    WorldBank([room("roomA"), room("roomB")]).save(bank)
    _edit_bank(bank, 0, **change)
    for args in (["worlds", str(bank)],
                 ["eval", "--method", "random", "--worlds", str(bank), "--episodes", "1", "--envs", "1",
                  "--max-steps", "2", "--out", str(tmp_path / "run")],
                 ["view", str(bank), "--world", "roomB", "--steps", "2", "--out", str(tmp_path / "v.png")]):
        r = runner.invoke(app, args)
        one_line_error(r, message)
        assert "--name" not in r.stderr


def test_index_that_is_not_a_list_of_entries(tmp_path):
    bank = tmp_path / "b.h5"
    WorldBank([room()]).save(bank)
    with h5py.File(bank, "r+") as fh:
        fh.attrs["index"] = "[1, 2]"
    one_line_error(runner.invoke(app, ["worlds", str(bank)]), "index entry 0 is int, not a mapping")


# --- 16: world names -------------------------------------------------------------------------------
@pytest.mark.parametrize("name, message", [("n" * 100_000, "has 100,000 characters; the limit is 200"),
                                           ("a\x1b[31mred", "control characters"), ("a\nb", "control characters"),
                                           ("evil\u202etxt", "control characters"), ("  ", "non-empty")])
def test_world_names_are_short_and_printable(tmp_path, name, message):
    png(tmp_path / "room.png")
    t0 = time.perf_counter()
    r = runner.invoke(app, ["import-world", str(tmp_path / "room.png"), "--resolution", "0.1", "--name", name,
                            "--out", str(tmp_path / "b.h5")])
    one_line_error(r, message)
    assert time.perf_counter() - t0 < 10 and len(r.stderr) < 500
    assert not (tmp_path / "b.h5").exists()
    room("x" * 200)  # the limit itself is fine, as are brackets and non-Latin letters
    room("[b]Zürich 東京 [/b]")


# --- 7: a SubT world without its .dot graph -------------------------------------------------------------
def test_sdf_without_dot_imports_with_a_note(tmp_path):
    sdf = _write_world(tmp_path, dot=False)
    bank = tmp_path / "b.h5"
    r = runner.invoke(app, ["import-world", str(sdf), "--out", str(bank)])
    assert r.exit_code == 0, r.output
    assert "the .dot graph check was skipped" in r.stdout
    w = WorldBank.load(bank)[0]
    assert w.provenance["dot_check"] is None
    assert any("no .dot tile graph beside the .sdf" in a for a in w.provenance["approximate"])
    r = runner.invoke(app, ["import-world", str(sdf), "--out", str(bank), "--append", "--name", "again"])
    assert r.exit_code == 0 and "(2 worlds)" in r.stdout, r.output


# --- 8: outputs that are inputs ------------------------------------------------------------------------
def test_import_never_writes_over_what_it_reads(tmp_path):
    png(tmp_path / "img.png")
    before = (tmp_path / "img.png").read_bytes()
    one_line_error(runner.invoke(app, ["import-world", str(tmp_path / "img.png"), "--resolution", "0.1",
                                       "--out", str(tmp_path / "img.png"), "--force"]), "is the input")
    y = write_map(tmp_path, arena(), suffix=".png", name="map")
    one_line_error(runner.invoke(app, ["import-world", str(y), "--out", str(tmp_path / "map.png"), "--force"]),
                   "is the input")
    sdf = _write_world(tmp_path)
    for target in (sdf.with_suffix(".dot"), tmp_path / "tile_catalog.json"):
        one_line_error(runner.invoke(app, ["import-world", str(sdf), "--out", str(target), "--force"]),
                       "is the input")
    assert (tmp_path / "img.png").read_bytes() == before
    Image.open(tmp_path / "map.png").load()
    assert sdf.with_suffix(".dot").read_text().startswith("graph")


# --- 6: concurrent appends take turns ---------------------------------------------------------------------
def test_concurrent_appends_keep_every_world(tmp_path, monkeypatch):
    bank = tmp_path / "b.h5"
    WorldBank([room("first")]).save(bank)
    real = WorldBank.load.__func__

    def slow_load(cls, *a, **kw):  # widen the read-modify-write window, as a large bank would
        out = real(cls, *a, **kw)
        time.sleep(0.3)
        return out

    monkeypatch.setattr(WorldBank, "load", classmethod(slow_load))
    errors = []

    def append(k):
        try:
            WorldBank.append_to(bank, [room(f"w{k}")])
        except Exception as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=append, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert sorted(e["name"] for e in WorldBank.index(bank)) == ["first", "w0", "w1", "w2", "w3"]
    assert [p.name for p in tmp_path.iterdir()] == ["b.h5"]  # no lock or temporary file left


# --- 15: hints ---------------------------------------------------------------------------------------------
def test_a_folder_is_not_reported_as_missing(tmp_path):
    (tmp_path / "dir.h5").mkdir()
    one_line_error(runner.invoke(app, ["worlds", str(tmp_path / "dir.h5")]), "is a folder, not a world bank")
    one_line_error(runner.invoke(app, ["eval", "--worlds", str(tmp_path / "dir.h5"), "--out", str(tmp_path / "r")]),
                   "is a folder, not a world bank")
    (tmp_path / "imgdir").mkdir()
    y = write_map(tmp_path, arena())
    y.write_text(y.read_text().replace("image: m.pgm", "image: imgdir"))
    one_line_error(runner.invoke(app, ["import-world", str(y), "--out", str(tmp_path / "b.h5")]),
                   "is a folder: give a PGM or PNG file")


def _huge_png_header(path, w, h):
    png(path)
    data = bytearray(path.read_bytes())
    data[16:24] = struct.pack(">II", w, h)  # IHDR width, height
    data[29:33] = struct.pack(">I", zlib.crc32(bytes(data[12:29])) & 0xFFFFFFFF)
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("w, h", [(9000, 9000), (20000, 10000), (100000, 100000)])
def test_huge_images_get_our_limit_not_pils_bomb_text(tmp_path, w, h):
    _huge_png_header(tmp_path / "huge.png", w, h)
    r = runner.invoke(app, ["import-world", str(tmp_path / "huge.png"), "--resolution", "1",
                            "--out", str(tmp_path / "b.h5")])
    one_line_error(r, f"is {w}x{h} pixels, over the limit of 64,000,000")
    assert "decompression bomb" not in r.stderr
    assert Image.MAX_IMAGE_PIXELS is not None  # PIL's own guard is back for everyone else
