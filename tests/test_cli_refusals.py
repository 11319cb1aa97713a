"""Commands under hostile use: read-only outputs and stale swap folders
found before any work, outputs that would replace inputs, config files of the wrong
types, counts beyond what fits, and user text printed literally."""

import os
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

import toolkit.dataset.collect as collect_module
import toolkit.evaluate.runner as runner_module
import toolkit.rundir as rundir
from cli import app
from tests.dataset.conftest import collect_to
from tests.test_cli_worlds import one_line_error
from tests.worldgen.test_bad_input import png, room
from toolkit.worldgen.bank import WorldBank

runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture()
def bank(tmp_path):
    path = tmp_path / "bank.h5"
    WorldBank([room("roomA"), room("roomB")]).save(path)
    return path


def forbid_work(monkeypatch):
    """Fail the test if a rollout starts: refusals must come before any work."""

    def forbidden(*a, **kw):
        raise AssertionError("the command started working before refusing")

    monkeypatch.setattr(runner_module, "run_episodes", forbidden)
    monkeypatch.setattr(collect_module, "run_episodes", forbidden)


@pytest.fixture()
def no_work(monkeypatch):
    forbid_work(monkeypatch)


def _eval(bank, out, *extra):
    return run("eval", "--method", "random", "--worlds", bank, "--episodes", 1, "--envs", 1, "--max-steps", 3,
               "--out", out, *extra)


# --- 5, 13: read-only outputs are refused before work ------------------------------------------------------
def test_read_only_outputs_are_refused_before_any_work(bank, tmp_path, monkeypatch):
    ro = tmp_path / "ro"
    ro.mkdir()
    ds = collect_to(tmp_path / "ds-v0", bank, method="random", episodes=2, envs=1).path
    forbid_work(monkeypatch)
    png(tmp_path / "room.png")
    real = os.access
    # a read-only mount refuses even root, which CI runs as: stand it in with os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if ro in (Path(p), *Path(p).parents) else real(p, mode))
    commands = {
        "import-world": ["import-world", tmp_path / "room.png", "--resolution", 0.1, "--out", ro / "b.h5"],
        "gen-worlds": ["gen-worlds", "--count", 1, "--size", 40, "--out", ro / "g.h5"],
        "view": ["view", bank, "--world", "roomA", "--steps", 2, "--out", ro / "v.png"],
        "export": ["dataset", "export", ds, "--out", ro / "x.h5"],
        "merge": ["dataset", "merge", ds, "--out", ro / "m-v0"],
        "collect": ["collect", "--method", "random", "--worlds", bank, "--episodes", 2, "--envs", 1,
                    "--max-steps", 3, "--out", ro / "c-v0"],
        "eval": ["eval", "--method", "random", "--worlds", bank, "--episodes", 1, "--out", ro / "run"],
        "default-worlds": ["default-worlds", "--out", ro / "worlds"],
        "preview": ["worlds", bank, "--preview", ro / "previews"],
    }
    for name, args in commands.items():
        one_line_error(run(*args), "read-only or not yours")
    assert list(ro.iterdir()) == []


def test_stale_swap_folder_that_cannot_be_cleared_is_refused_before_the_run(bank, tmp_path, monkeypatch):
    assert _eval(bank, tmp_path / "run").exit_code == 0
    (tmp_path / ".run.old").mkdir()
    (tmp_path / ".run.old/manifest.json").write_text("{}")
    # cleared when it can be (the common case) ...
    assert _eval(bank, tmp_path / "run", "--force").exit_code == 0 and not (tmp_path / ".run.old").exists()
    # ... refused before the run when it cannot (not root, someone else's files)
    (tmp_path / ".run.old").mkdir()

    def denied(path, *a, **kw):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(rundir.shutil, "rmtree", denied)
    monkeypatch.setattr(runner_module, "run_episodes", lambda *a, **kw: pytest.fail("ran before refusing"))
    one_line_error(_eval(bank, tmp_path / "run", "--force"), "cannot clear the stale")
    monkeypatch.undo()
    shutil.rmtree(tmp_path / ".run.old")
    (tmp_path / ".run.old").write_text("someone's file")  # not ours: never deleted
    one_line_error(_eval(bank, tmp_path / "run", "--force"), "is in the way of replacing")
    assert (tmp_path / ".run.old").read_text() == "someone's file"
    assert (tmp_path / "run/manifest.json").is_file()


# --- 8, 9: outputs that are inputs or exist ------------------------------------------------------------------
def test_export_into_its_own_dataset_is_refused(bank, tmp_path):
    ds = collect_to(tmp_path / "ds-v0", bank, method="random", episodes=2, envs=1).path
    before = (ds / "data/main_data.hdf5").read_bytes()
    one_line_error(run("dataset", "export", ds, "--out", ds / "data/main_data.hdf5", "--force"), "lies inside the input")
    assert (ds / "data/main_data.hdf5").read_bytes() == before


def test_default_worlds_never_replaces_without_force(tmp_path, no_work):
    (tmp_path / "D").mkdir()
    (tmp_path / "D/subt.h5").write_bytes(b"mine")
    one_line_error(run("default-worlds", "--out", tmp_path / "D"), "already exists")
    assert (tmp_path / "D/subt.h5").read_bytes() == b"mine"
    (tmp_path / "afile").write_text("x")
    one_line_error(run("default-worlds", "--out", tmp_path / "afile/such/D"), "is a file, not a folder")
    assert not (tmp_path / "no").exists()


# --- 12: config files: types, not only keys -----------------------------------------------------------------
@pytest.mark.parametrize("line, message", [
    ("episodes: ten", "episodes must be an integer, got 'ten'"),
    ("seed: [1]", "seed must be an integer, got [1]"),
    ("sim: 5", "sim must be a mapping of settings"),
    ("methods: [a, b]", "'methods' must map method names"),
    ("alpha_range: ab", "alpha_range must be a list of 2 values"),
    ("worlds: 5", "worlds must be a string, got 5"),
    ("world_names: roomA", "world_names must be a list of strings, got 'roomA'"),
    ("world_names: [roomA, 3]", "world_names[1] must be a string, got 3"),
    ("envs: 2.5", "envs must be an integer, got 2.5"),
    ("envs: true", "envs must be an integer, got True"),
    ("episodes: 1.0e+15", "over the limit of 10,000,000"),
    ("sim: {max_steps: 1000000000000}", "SimConfig.max_steps must be at most"),
    ("sim: {dt: 1.0e+308}", "SimConfig.dt must be at most"),
    ("sim: {camera_range: .nan}", "sim.camera_range must be a finite number"),
    ("split: 5", "split must be a string"),
])
@pytest.mark.parametrize("command", ["eval", "collect"])
def test_config_values_are_type_checked(bank, tmp_path, no_work, line, message, command):
    base = {"worlds": str(bank), "episodes": "1", "envs": "1", "sim": "{max_steps: 5}"}
    key, value = line.split(":", 1)
    base[key] = value.strip()
    cfg = tmp_path / "c.yaml"
    cfg.write_text("".join(f"{k}: {v}\n" for k, v in base.items()))
    one_line_error(run(command, "--method", "random", "--config", cfg, "--out", tmp_path / "out"), message)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", ["eval", "collect"])
def test_binary_config_file(tmp_path, command):
    cfg = tmp_path / "c.yaml"
    cfg.write_bytes(bytes(range(256)) * 4)
    one_line_error(run(command, "--config", cfg, "--out", tmp_path / "out"), "give a YAML file")


# --- 13: counts beyond what fits ---------------------------------------------------------------------------------
def test_counts_beyond_what_fits_are_refused(bank, tmp_path, no_work):
    one_line_error(run("gen-worlds", "--count", 10**12, "--size", 40, "--out", tmp_path / "g.h5"),
                   "over the limit of 100,000 worlds")
    one_line_error(run("gen-worlds", "--count", 90_000, "--size", 300, "--resolution", 0.1, "--out", tmp_path / "g.h5"),
                   "would need about")
    one_line_error(run("eval", "--worlds", bank, "--episodes", 5_000_000, "--max-steps", 100_000,
                       "--out", tmp_path / "r"), "would need about")
    one_line_error(run("collect", "--worlds", bank, "--episodes", 100, "--envs", 60_000, "--max-steps", 1_000_000,
                       "--out", tmp_path / "c-v0"), "would need about")
    one_line_error(run("view", bank, "--world", "roomA", "--seed", -1, "--out", tmp_path / "v.png"),
                   "must be non-negative")
    assert list(tmp_path.iterdir()) == [bank]


def test_bench_sim_refuses_more_threads_than_numba_runs():
    import numba

    one_line_error(run("bench", "sim", "--threads", numba.config.NUMBA_NUM_THREADS + 3, "--envs", 4, "--beams", 8,
                       "--steps", 1, "--repeats", 1, "--no-compile"), "numba threads")


# --- 14: user text printed literally ----------------------------------------------------------------------------------
def test_bracketed_text_is_printed_literally(tmp_path):
    r = run("import-world", tmp_path / "[b]nothere.png", "--resolution", 0.1, "--out", tmp_path / "b.h5")
    one_line_error(r, "[b]nothere.png")
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 0.1\norigin: hello\nnegate: 0\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.2\n")
    one_line_error(run("import-world", tmp_path / "m.yaml", "--out", tmp_path / "b.h5"),
                   "'origin' must be [x, y, yaw], got 'hello'")


@pytest.mark.parametrize("name", ["[b]bold[/b] [red]x", "x[/b]", "[link=http://x]y"])
def test_world_names_with_brackets_in_tables_and_progress(tmp_path, name):
    png(tmp_path / "room.png")
    r = run("import-world", tmp_path / "room.png", "--resolution", 0.1, "--name", name, "--out", tmp_path / "b.h5")
    assert r.exit_code == 0 and f"{name}: 6.0 x 4.0 m" in r.stdout, r.output
    r = run("worlds", tmp_path / "b.h5")
    assert r.exit_code == 0 and name in r.stdout, r.output
    r = _eval(tmp_path / "b.h5", tmp_path / "run")
    assert r.exit_code == 0 and name in r.stdout and "Traceback" not in r.output, r.output


def test_json_output_is_strict(capsys):
    import json

    from toolkit.cli.app import print_json

    print_json({"a": float("nan"), "b": [float("inf"), 1.5], "c": "[b]x"})
    text = capsys.readouterr().out
    assert json.loads(text, parse_constant=lambda c: pytest.fail(c)) == {"a": None, "b": [None, 1.5], "c": "[b]x"}


def test_interrupted_eval_says_nothing_was_written(bank, tmp_path, monkeypatch):
    def interrupted(*a, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner_module, "run_episodes", interrupted)
    r = _eval(bank, tmp_path / "run")
    assert r.exit_code == 130 and "nothing was written" in r.stderr and "finished work was kept" not in r.stderr
    assert not (tmp_path / "run").exists()


def test_option_numbers_that_are_not_finite(bank, tmp_path, no_work):
    one_line_error(run("gen-worlds", "--count", 1, "--size", "nan", "--out", tmp_path / "g.h5"), "got nan")
    one_line_error(run("gen-worlds", "--count", 1, "--difficulty", "nan..1", "--out", tmp_path / "g.h5"),
                   "need 0 <= LO <= HI <= 1")
    one_line_error(run("eval", "--worlds", bank, "--alpha", "nan", "--out", tmp_path / "r"), "must be a finite number")
    one_line_error(run("view", bank, "--world", "roomA", "--alpha", "inf", "--out", tmp_path / "v.png"),
                   "must be a finite number")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bank.h5"]


# --- 4: a full disk under every writing command -----------------------------------------------------------
def _disk_full(monkeypatch):
    """Every plain file write fails with ENOSPC (how HDF5 images and CSV files reach the disk)."""
    import errno

    import toolkit.h5file as h5file

    real = open

    def full(path, mode="r", *a, **kw):
        if "w" in mode or "a" in mode:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(path, mode, *a, **kw)

    monkeypatch.setattr(h5file, "open", full, raising=False)
    monkeypatch.setattr(rundir, "open", full, raising=False)


def test_full_disk_is_one_line_for_every_writer(bank, tmp_path, monkeypatch):
    ds = collect_to(tmp_path / "ds-v0", bank, method="random", episodes=2, envs=1).path
    png(tmp_path / "room.png")
    _disk_full(monkeypatch)
    outs = {"run": ["eval", "--method", "random", "--worlds", bank, "--episodes", 1, "--envs", 1, "--max-steps", 3],
            "g.h5": ["gen-worlds", "--count", 1, "--size", 40],
            "b.h5": ["import-world", tmp_path / "room.png", "--resolution", 0.1],
            "x.h5": ["dataset", "export", ds],
            "m-v0": ["dataset", "merge", ds]}
    for name, args in outs.items():
        r = run(*args, "--out", tmp_path / name)
        one_line_error(r, f"the disk is full at '{tmp_path / name}' (No space left on device)")
        assert not (tmp_path / name).exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


# --- a second writer, while the first holds the output ---------------------------------------------------
def test_a_second_writer_is_refused_at_once(bank, tmp_path, shared_dir, no_work):
    from tests.test_rundir import held_elsewhere

    commands = {
        "run": ["eval", "--method", "random", "--worlds", bank, "--episodes", 1, "--envs", 1, "--max-steps", 3],
        "c-v0": ["collect", "--method", "random", "--worlds", bank, "--episodes", 1, "--envs", 1, "--max-steps", 3],
        "study": ["reproduce", "--subt-dir", shared_dir / "subt"],
    }
    for name, args in commands.items():
        with held_elsewhere(tmp_path / name) as pid:
            one_line_error(run(*args, "--out", tmp_path / name), f"is being written by another command (pid {pid}:")
        assert not (tmp_path / name).exists()
    # the holders were killed (SIGKILL): their lock files stay, locked by no one, and
    # the next writer takes each over (and removes it when done)
    assert sorted(p.name for p in tmp_path.iterdir()) == [".c-v0.lock", ".run.lock", ".study.lock", "bank.h5"]
    for name in commands:
        with rundir.owned(tmp_path / name):
            pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bank.h5"]


# --- reproduce: the study's seed, and every refusal before work -----------------------------------------------
def test_reproduce_refuses_before_any_work(tmp_path, shared_dir, monkeypatch):
    import json

    import toolkit.reproduce as reproduce_module

    monkeypatch.setattr(reproduce_module, "_worlds", lambda *a: pytest.fail("the study started working"))
    study = tmp_path / "study"
    study.mkdir()
    record = '{"budget": "smoke", "seed": 0, "expected": "", "steps": {"worlds": 1.0}}'
    (study / "reproduce.json").write_text(record)
    subt = ["--subt-dir", shared_dir / "subt"]
    one_line_error(run("reproduce", "--out", study, "--seed", 7, *subt),
                   "holds a reproduction of seed 0: choose another --out, or give --seed 0 to continue it")
    assert (study / "reproduce.json").read_text() == record  # not relabelled
    one_line_error(run("reproduce", "--out", tmp_path / "neg", "--seed", -1, *subt), "--seed must be non-negative")
    one_line_error(run("reproduce", "--out", tmp_path / "nosubt", "--subt-dir", tmp_path / "none"),
                   "no SubT tile catalog at")
    (tmp_path / "afile").write_text("x")
    one_line_error(run("reproduce", "--out", tmp_path / "afile", *subt), "is a file, not a study folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "study"]
    assert json.loads((study / "reproduce.json").read_text())["seed"] == 0


def test_a_checkpoint_for_a_method_that_reads_none_is_refused(bank, tmp_path, no_work):
    (tmp_path / "x.pt").write_bytes(b"any")
    for command in ("eval", "collect"):
        one_line_error(run(command, "--method", "camera-frontier", "--checkpoint", tmp_path / "x.pt", "--worlds", bank,
                           "--out", tmp_path / "out-v0"), "runs no trained policy: leave out --checkpoint")
    assert not (tmp_path / "out-v0").exists()


def test_a_collection_that_fails_before_any_episode_leaves_nothing(bank, tmp_path, monkeypatch):
    def broken(*a, **kw):
        raise ValueError("actions contain NaN or infinity")

    monkeypatch.setattr(collect_module, "run_episodes", broken)
    with pytest.raises(ValueError):
        collect_to(tmp_path / "ds-v0", bank, method="random", episodes=2, envs=1)
    assert not (tmp_path / "ds-v0").exists()  # an empty dataset would only block the next try
    monkeypatch.undo()
    assert collect_to(tmp_path / "ds-v0", bank, method="random", episodes=2, envs=1).episodes == 2
