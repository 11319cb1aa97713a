"""Run folders that no run writes (edited or damaged files) and options out of range
are refused on read, before any figure: one error line, exit 1, and nothing written
(an earlier figure or report stays as it was)."""

import csv
import json
import shutil

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from cli import app
from tests.analysis.helpers import eval_run, three_episodes, train_run
from tests.test_cli_worlds import one_line_error

FIX = "the file was edited or damaged: rerun the command that wrote the run"


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def edit_csv(folder, row, column, value):
    with open(folder / "episodes.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    rows[row][column] = value
    with open(folder / "episodes.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def edit_manifest(folder, change):
    m = json.loads((folder / "manifest.json").read_text())
    change(m)
    (folder / "manifest.json").write_text(json.dumps(m))


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    base = tmp_path_factory.mktemp("template")
    cfe = eval_run(base / "cfe", "camera-frontier", three_episodes())
    mfe = eval_run(base / "mfe", "map-frontier", three_episodes())
    train_run(base / "train", [{"world": "w", "area": 100.0}] * 4)
    out = base / "out"
    out.mkdir()
    # an earlier figure and report, which a refused --force must leave as they were
    assert run("plot", "fig7", cfe, mfe, "--out", out / "f.png").exit_code == 0
    assert run("report", cfe, mfe, "--out", out / "R.md").exit_code == 0
    return base


@pytest.fixture()
def folders(template, tmp_path):
    """(cfe, mfe, train, out): fresh copies of the template's runs and outputs."""
    for name in ("cfe", "mfe", "train", "out"):
        shutil.copytree(template / name, tmp_path / name)
    return tuple(tmp_path / name for name in ("cfe", "mfe", "train", "out"))


def on_disk(out):
    return {p.name: p.read_bytes() for p in out.iterdir()}


def refused(r, message, out, before):
    one_line_error(r, message)
    assert FIX in r.stderr or "--bins" in r.stderr or "--window" in r.stderr
    assert on_disk(out) == before


# (run, row, column, value, the one line)
NUMBERS = [
    ("cfe", 0, "searched_m2", "-5000", "'{cfe}': episodes.csv row 1 has searched_m2 -5000, negative"),
    ("cfe", 1, "searched_m2", "inf", "row 2 has searched_m2 inf, not a finite number"),
    ("cfe", 2, "searched_m2", "nan", "row 3 has searched_m2 nan, not a finite number"),
    ("cfe", 0, "alpha", "7", "row 1 has alpha 7, above 1"),
    ("cfe", 0, "time_s", "0", "row 1 has time_s 0, not positive"),
    ("cfe", 0, "time_s", "900", "row 1 has time_s 900, longer than the run's budget of 50 s"),
    ("cfe", 1, "episode", "0", "row 2 has episode 0, an episode id given twice"),
    ("cfe", 0, "collisions", "-1", "row 1 has collisions -1, negative"),
    ("cfe", 0, "steps", "2.5", "row 1 has steps 2.5, not a whole number"),
    ("cfe", 0, "artifacts_found", "9", "row 1 has artifacts_found 9, more than the world's artifacts_total"),
    ("train", 2, "level", "-3", "'{train}': episodes.csv row 3 has level -3, negative"),
    ("train", 1, "episode", "0", "row 2 has episode 0, an episode id given twice"),
]


@pytest.mark.parametrize("which, row, column, value, message", NUMBERS)
def test_impossible_numbers(folders, which, row, column, value, message):
    cfe, mfe, train, out = folders
    before = on_disk(out)
    target = {"cfe": cfe, "train": train}[which]
    edit_csv(target, row, column, value)
    message = message.format(cfe=cfe, train=train)
    if which == "train":
        refused(run("plot", "fig8", train, "--out", out / "f.png", "--force"), message, out, before)
    else:
        for cmd in (["plot", "fig7"], ["plot", "compare"], ["plot", "sensitivity"]):
            refused(run(*cmd, cfe, mfe, "--out", out / "f.png", "--force"), message, out, before)
    refused(run("report", target, mfe, "--out", out / "R.md", "--force"), message, out, before)


@pytest.mark.parametrize("which, column, value", [("cfe", "searched_m2", "lots"), ("cfe", "time_s", "soon"),
                                                   ("cfe", "alpha", "half"), ("train", "level", "two"),
                                                   ("train", "steps", "")])
def test_text_where_numbers_belong(folders, which, column, value):
    cfe, mfe, train, out = folders
    before = on_disk(out)
    target = {"cfe": cfe, "train": train}[which]
    edit_csv(target, 1, column, value)
    message = f"'{target}': episodes.csv row 2 has {column} {value!r}, not a number"
    cmd = ["plot", "fig8", train] if which == "train" else ["plot", "compare", cfe, mfe]
    refused(run(*cmd, "--out", out / "f.png", "--force"), message, out, before)
    refused(run("report", target, mfe, "--out", out / "R.md", "--force"), message, out, before)


@pytest.mark.parametrize("change, message", [
    (lambda m: m["config"]["sim"].update(dt=-0.5), "manifest.json has config.sim.dt -0.5, not a positive number"),
    (lambda m: m["config"]["sim"].update(max_steps=0), "config.sim.max_steps 0, not a whole number of at least 1"),
    (lambda m: m["config"]["sim"].update(v_max="fast"), "config.sim.v_max 'fast', not a positive number"),
    (lambda m: m.update(episodes=99), "manifest.json says 99 episodes, episodes.csv has 3 rows"),
    (lambda m: m["config"].update(method="random"), "row 1 has method 'camera-frontier', not the manifest's method"),
])
def test_manifests_that_lie(folders, change, message):
    cfe, mfe, train, out = folders
    before = on_disk(out)
    edit_manifest(cfe, change)
    refused(run("plot", "compare", cfe, mfe, "--out", out / "f.png", "--force"), message, out, before)
    refused(run("report", cfe, mfe, "--out", out / "R.md", "--force"), message, out, before)


@pytest.mark.parametrize("damage, message", [
    (lambda a: a.__setitem__((1, 5), np.inf), "curves.h5 searched_m2 row 2 step 5 holds inf"),
    (lambda a: a.__setitem__((0, 3), -2.0), "curves.h5 searched_m2 row 1 step 3 holds -2"),
    ("width", "curves.h5 searched_m2 has 51 steps a row, the manifest's max_steps 100 gives 101"),
    ("dt", "curves.h5 has dt 0.25 s, the manifest 0.5 s"),
])
def test_curves_that_disagree(folders, damage, message):
    cfe, mfe, train, out = folders
    before = on_disk(out)
    with h5py.File(cfe / "curves.h5", "r+") as fh:
        a = fh["searched_m2"][()]
        if damage == "dt":
            fh.attrs["dt"] = 0.25
        else:
            if damage == "width":
                a = a[:, :51]
            else:
                damage(a)
            del fh["searched_m2"]
            fh.create_dataset("searched_m2", data=a)
    refused(run("plot", "compare", cfe, mfe, "--out", out / "f.png", "--force"), message, out, before)
    refused(run("report", cfe, mfe, "--out", out / "R.md", "--force"), message, out, before)


def test_options_out_of_range(folders):
    cfe, mfe, train, out = folders
    before = on_disk(out)
    for bins in ("100000000", "0"):  # a hundred million bins hung; none divided by zero
        refused(run("plot", "fig7", cfe, mfe, "--bins", bins, "--out", out / "f.png", "--force"),
                f"--bins must be 1 to 1000 (equal bins of alpha over [0, 1]), got {bins}", out, before)
    refused(run("plot", "fig8", train, "--window", "0", "--out", out / "g.png"), "--window must be at least 1", out,
            before)
    # a window longer than the run draws the run's curves (it crashed): the same as the run's length, and said
    huge = 10**23
    r = run("plot", "fig8", train, "--window", str(huge), "--out", out / "g.png")
    assert r.exit_code == 0, r.output
    assert "last rolling mean 2.00 m²/s" in r.stdout and "note: the window of 100,000,000,000,000,000,000,000 " \
           "episodes is longer than the longest run: it is cut to that run's 4 episodes" in r.stdout
    side = json.loads((out / "g.json").read_text())
    same = run("plot", "fig8", train, "--window", "4", "--out", out / "h.png")
    assert same.exit_code == 0 and side["window"] == 4
    assert side["final"] == json.loads((out / "h.json").read_text())["final"]
