"""Training, its checkpoints and exports under hostile use: a second writer, Ctrl-C
inside an iteration, an interrupted --force, damaged, diverged and foreign
checkpoints, crafted files, bad warm starts, impossible settings, and export outputs
that are not exports; each case by its exit code, its one line, and what is on disk
after."""

import csv
import json
import shutil
import zipfile

import pytest
import torch
import yaml
from typer.testing import CliRunner

from cli import app
from tests.rl.conftest import SIM
from tests.test_cli_worlds import one_line_error
from tests.test_rundir import held_elsewhere
from toolkit.rl.checkpoint import load_checkpoint, non_finite
from toolkit.rundir import read_run

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def train(*args):
    return invoke("train", *args, "--threads", 1, "--torch-threads", 1)


def write_config(path, banks, **changes):
    proc, subt = banks
    data = {"worlds": str(proc), "subt_worlds": str(subt), "envs": 6, "iterations": 4, "checkpoint_every": 1,
            "sim": SIM.to_dict(), "ppo": {"num_steps_per_env": 10, "num_mini_batches": 2},
            "curriculum": {"held_out": []}}
    for key, value in changes.items():
        if isinstance(value, dict):
            data[key] = {**data.get(key, {}), **value}
        else:
            data[key] = value
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def config(banks, tmp_path_factory):
    return write_config(tmp_path_factory.mktemp("cfg") / "tiny.yaml", banks)


@pytest.fixture(scope="module")
def reference(config, tmp_path_factory):
    """An uninterrupted 4-iteration run, checkpointed every iteration."""
    run = tmp_path_factory.mktemp("ref") / "run"
    r = train("--config", config, "--out", run)
    assert r.exit_code == 0, r.output
    return run


def interrupt_update(monkeypatch, call: int) -> None:
    """Ctrl-C inside the ``call``-th PPO update of the process, after the update changed
    the parameters and the optimiser (the worst moment: nothing of it may be saved)."""
    from rsl_rl.algorithms import PPO

    real, calls = PPO.update, []

    def update(self):
        out = real(self)
        calls.append(1)
        if len(calls) == call:
            raise KeyboardInterrupt
        return out

    monkeypatch.setattr(PPO, "update", update)


def assert_same_state(a: dict, b: dict) -> None:
    """Two checkpoints hold the same training state (wall time aside)."""
    assert a["iter"] == b["iter"]
    assert {k: v for k, v in a["infos"].items() if k != "wall_s"} == {k: v for k, v in b["infos"].items()
                                                                       if k != "wall_s"}
    for part in ("actor_state_dict", "critic_state_dict"):
        assert a[part].keys() == b[part].keys()
        different = [k for k in a[part] if not torch.equal(a[part][k], b[part][k])]
        assert different == [], (part, different)
    sa, sb = a["optimizer_state_dict"]["state"], b["optimizer_state_dict"]["state"]
    assert sa.keys() == sb.keys()
    for k in sa:
        assert all(torch.equal(torch.as_tensor(sa[k][n]), torch.as_tensor(sb[k][n])) for n in sa[k]), k
    assert a["learning_rate"] == b["learning_rate"] and a["curriculum"] == b["curriculum"]
    assert torch.equal(a["torch_rng"], b["torch_rng"])


def rows(run) -> list[dict]:
    """episodes.csv without the wall-clock column."""
    with open(run / "episodes.csv", newline="") as fh:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(fh)]


# --- Ctrl-C saves the last finished iteration, exactly -------------------------------------------------
def test_ctrl_c_inside_an_update_saves_the_last_finished_iteration(config, reference, tmp_path, monkeypatch):
    run = tmp_path / "run"
    interrupt_update(monkeypatch, 3)
    r = train("--config", config, "--out", run)
    assert r.exit_code == 130, r.output
    assert r.stderr.strip().splitlines()[-1] == (
        f"interrupted: '{run}/checkpoints/latest.pt' holds iteration 2, the last one finished: continue with "
        f"'autosearch train --resume {run}'")
    saved = load_checkpoint(run / "checkpoints" / "latest.pt")
    clean = load_checkpoint(reference / "checkpoints" / "model_000002.pt")
    assert_same_state(saved, clean)  # not one Adam step, episode or env-step of iteration 3
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["latest.pt", "model_000001.pt",
                                                                       "model_000002.pt"]
    m = read_run(run).manifest
    assert (m["status"], m["iterations"], m["episodes"]) == ("interrupted", 2, clean["infos"]["episodes"])
    assert rows(run) == rows(reference)[: clean["infos"]["episodes"]]
    monkeypatch.undo()
    # resumed to 4, it is the uninterrupted run's iteration 2 resumed to 4
    other = tmp_path / "other"
    shutil.copytree(reference, other)
    shutil.copy(other / "checkpoints" / "model_000002.pt", other / "checkpoints" / "latest.pt")
    for folder in (run, other):
        r = train("--resume", folder, "--iterations", 4)
        assert r.exit_code == 0 and "finished: 4 iterations" in r.stdout, r.output
    assert_same_state(load_checkpoint(run), load_checkpoint(other))
    assert rows(run) == rows(other) and [int(x["episode"]) for x in rows(run)] == list(range(len(rows(run))))


# --- a run folder has one writer -----------------------------------------------------------------------
def test_a_second_train_into_a_run_folder_is_refused(config, reference, tmp_path):
    run = tmp_path / "run"
    with held_elsewhere(run) as pid:
        one_line_error(train("--config", config, "--out", run), f"run folder '{run}' is being written by another "
                                                                 f"command (pid {pid}:")
        one_line_error(train("--config", config, "--out", run, "--force"), "is being written by another command")
    assert not run.exists()
    copy = tmp_path / "copy"
    shutil.copytree(reference, copy)
    before = (copy / "manifest.json").read_text()
    with held_elsewhere(copy):
        one_line_error(train("--resume", copy, "--iterations", 6), "is being written by another command")
    assert (copy / "manifest.json").read_text() == before


# --- --force swaps in only a finished run ---------------------------------------------------------------
def test_force_replaces_a_run_only_with_a_finished_one(config, reference, banks, tmp_path, monkeypatch):
    run = tmp_path / "run"
    shutil.copytree(reference, run)
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    interrupt_update(monkeypatch, 2)
    r = train("--config", config, "--out", run, "--force")
    assert r.exit_code == 130, r.output
    assert r.stderr.strip().splitlines()[-1] == (f"interrupted: '{run}' was left as it was; the new run was discarded "
                                                 "(run it again to replace the run)")
    monkeypatch.undo()
    diverging = write_config(tmp_path / "lr.yaml", banks, ppo={"learning_rate": 1e6})
    one_line_error(train("--config", diverging, "--out", run, "--force"),
                   f"the new run was discarded and '{run}' left as it was")
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lr.yaml", "run"]  # no new folder left beside it
    one = write_config(tmp_path / "one.yaml", banks, iterations=1)
    r = train("--config", one, "--out", run, "--force")
    assert r.exit_code == 0, r.output
    assert read_run(run).manifest["iterations"] == 1 and sorted(p.name for p in tmp_path.iterdir()) == [
        "lr.yaml", "one.yaml", "run"]


# --- divergence, damage -----------------------------------------------------------------------------------
def test_a_diverging_run_stops_at_its_last_finite_iteration(banks, tmp_path):
    run = tmp_path / "run"
    r = train("--config", write_config(tmp_path / "lr.yaml", banks, ppo={"learning_rate": 1e6}), "--out", run)
    one_line_error(r, "training diverged at iteration ")
    line = r.stderr.strip()
    diverged = int(line.split("training diverged at iteration ")[1].split(":")[0])
    assert f"holds iteration {diverged - 1}, the last finite state: train again with a lower ppo.learning_rate" in line
    ckpt = load_checkpoint(run / "checkpoints" / "latest.pt")
    assert ckpt["iter"] == diverged - 1
    assert non_finite(ckpt["actor_state_dict"]) == [] and non_finite(ckpt["critic_state_dict"]) == []
    m = read_run(run).manifest
    assert (m["status"], m["iterations"]) == ("diverged", diverged - 1)
    assert len(read_run(run)) == ckpt["infos"]["episodes"]


def nan_actor(src, dst):
    data = torch.load(src, weights_only=True)
    data["actor_state_dict"] = {k: torch.full_like(v, float("nan")) if v.is_floating_point() else v
                                for k, v in data["actor_state_dict"].items()}
    torch.save(data, dst)


def flip_a_weight_byte(src, dst):
    """``dst``: ``src`` with one byte of its first tensor record changed (its CRC then fails)."""
    shutil.copy(src, dst)
    with zipfile.ZipFile(dst) as z:
        info = next(i for i in z.infolist() if "/data/" in i.filename)
    with open(dst, "r+b") as fh:
        fh.seek(info.header_offset + 26)
        n, m = (int.from_bytes(fh.read(2), "little") for _ in range(2))
        at = info.header_offset + 30 + n + m + 8
        fh.seek(at)
        byte = fh.read(1)
        fh.seek(at)
        fh.write(bytes([byte[0] ^ 0x40]))


def test_damaged_and_diverged_checkpoints_are_refused_everywhere(reference, banks, tmp_path):
    proc, _ = banks
    latest = reference / "checkpoints" / "latest.pt"
    flip_a_weight_byte(latest, tmp_path / "crc.pt")
    assert torch.load(tmp_path / "crc.pt", weights_only=True)["format"]  # torch alone reads it without a word
    nan_actor(latest, tmp_path / "nan.pt")
    for name, message in (("crc.pt", "is damaged: its record data/0 fails its checksum (the file changed after it "
                                     "was written)"),
                          ("nan.pt", "hold NaN or infinity (the training diverged): use an earlier checkpoint")):
        ckpt = tmp_path / name
        one_line_error(invoke("export-policy", ckpt, "--out", tmp_path / "p.onnx"), message)
        one_line_error(invoke("eval", "--method", "ppo", "--checkpoint", ckpt, "--worlds", proc, "--episodes", 1,
                              "--out", tmp_path / "ev"), message)
        one_line_error(invoke("collect", "--method", "ppo", "--checkpoint", ckpt, "--worlds", proc, "--episodes", 1,
                              "--out", tmp_path / "c-v0"), message)
        run = tmp_path / f"run_{name}"
        shutil.copytree(reference, run)
        shutil.copy(ckpt, run / "checkpoints" / "latest.pt")
        one_line_error(train("--resume", run, "--iterations", 6), message)
        assert read_run(run).manifest["iterations"] == 4
    assert not any((tmp_path / p).exists() for p in ("p.onnx", "ev", "c-v0"))


# --- crafted files, foreign checkpoints, bad warm starts ----------------------------------------------------
def test_crafted_and_foreign_files_are_refused_in_one_line(reference, banks, tmp_path):
    proc, _ = banks
    good = torch.load(reference / "checkpoints" / "latest.pt", weights_only=True)
    torch.save({**good, "config": "hello"}, tmp_path / "cfg.pt")
    torch.save({**good, "rsl_rl": None}, tmp_path / "rsl.pt")
    (tmp_path / "raw.pt").write_bytes(__import__("pickle").dumps({"a": 1}, protocol=4))
    r = invoke("export-policy", reference, "--format", "torchscript", "--out", tmp_path / "ts.pt")
    assert r.exit_code == 0, r.output
    cases = (("cfg.pt", "its config is not what 'autosearch train' writes"),
             ("rsl.pt", "its rsl_rl is not what 'autosearch train' writes"),
             ("raw.pt", "is not a readable checkpoint"),  # and no torch warning before the line
             ("ts.pt", "is a TorchScript export (what 'autosearch export-policy' writes), not a training checkpoint"))
    for name, message in cases:
        ckpt = tmp_path / name
        one_line_error(invoke("eval", "--method", "ppo", "--checkpoint", ckpt, "--worlds", proc, "--episodes", 1,
                              "--out", tmp_path / "ev"), message)
        one_line_error(invoke("view", proc, "--world", "easy_a", "--policy", "ppo", "--checkpoint", ckpt, "--out",
                              tmp_path / "v.png"), message)
        one_line_error(invoke("collect", "--method", "ppo", "--checkpoint", ckpt, "--worlds", proc, "--episodes", 1,
                              "--out", tmp_path / "c-v0"), message)
        one_line_error(invoke("export-policy", ckpt, "--out", tmp_path / "x.onnx"), message)
    assert not any((tmp_path / p).exists() for p in ("ev", "v.png", "c-v0", "x.onnx"))


def test_a_foreign_latest_checkpoint_is_not_resumed(config, reference, banks, tmp_path):
    four = tmp_path / "four"
    r = train("--config", write_config(tmp_path / "four.yaml", banks, envs=4, iterations=1), "--out", four)
    assert r.exit_code == 0, r.output
    run = tmp_path / "run"
    shutil.copytree(reference, run)
    shutil.copy(four / "checkpoints" / "latest.pt", run / "checkpoints" / "latest.pt")
    before = (run / "episodes.csv").read_text()
    one_line_error(train("--resume", run, "--iterations", 6), "is not this run's checkpoint: its settings differ from "
                                                             "the run's manifest (envs)")
    assert (run / "episodes.csv").read_text() == before and read_run(run).manifest["config"]["envs"] == 6


def test_a_warm_start_that_diverges_or_reads_an_invalid_dataset_is_refused(config, banks, tmp_path):
    import h5py

    proc, _ = banks
    ds = tmp_path / "ds-v0"
    r = invoke("collect", "--method", "camera-frontier", "--worlds", proc, "--split", "train", "--episodes", 1,
               "--envs", 2, "--max-steps", SIM.max_steps, "--beams", SIM.lidar_beams, "--set",
               f"sim.crop_size={SIM.crop_size}", "--set", f"sim.crop_scales={list(SIM.crop_scales)}", "--out", ds)
    assert r.exit_code == 0, r.output
    one_line_error(train("--config", config, "--warm-start", ds, "--set", "warm_start.learning_rate=1.0e+9", "--out",
                         tmp_path / "run"), "the warm start gave a loss that is not finite (actor nan)")
    assert not (tmp_path / "run").exists()
    with h5py.File(ds / "data" / "main_data.hdf5", "r+") as fh:
        rewards = fh["episode_0/rewards"]
        values = rewards[()]
        values[3] = float("nan")
        rewards[...] = values
    one_line_error(invoke("dataset", "validate", ds), "is not a valid dataset")
    one_line_error(train("--config", config, "--warm-start", ds, "--out", tmp_path / "run"),
                   f"warm-start dataset '{ds}' is not valid: episode_0/rewards holds 1 NaN or infinite value(s)")
    assert not (tmp_path / "run").exists()


# --- impossible settings ----------------------------------------------------------------------------------
@pytest.mark.parametrize("section, key, value, message", [
    ("model", "activation", "banana", "model.activation 'banana': use one of elu, selu"),
    ("model", "hidden_dims", [], "model.hidden_dims []: give one or more layer widths"),
    ("model", "hidden_dims", [-5], "model.hidden_dims [-5]: give one or more layer widths, each at least 1"),
    ("model", "lidar_dense", 0, "model.lidar_dense must be at least 1, got 0"),
    ("model", "crop_dense", 0, "model.crop_dense must be at least 1, got 0"),
    ("model", "lidar_channels", [8, 0], "model.lidar_channels [8, 0]: each must be at least 1"),
    ("model", "init_std", -1.0, "model.init_std must be positive, got -1.0"),
    ("ppo", "num_mini_batches", 1000, "ppo.num_mini_batches (1,000) must not exceed the rollout's 60 transitions"),
    ("ppo", "num_steps_per_env", 10 ** 8, "would need about"),
    ("ppo", "clip_param", -0.2, "ppo.clip_param must be positive, got -0.2"),
    ("ppo", "max_grad_norm", -1.0, "ppo.max_grad_norm must be positive, got -1.0"),
    ("ppo", "desired_kl", -0.01, "ppo.desired_kl must be positive, got -0.01"),
    ("ppo", "entropy_coef", -1.0, "ppo.entropy_coef must be 0 or more, got -1.0"),
    (None, "envs", 100_000_000, "envs 100,000,000 (--envs) is over the limit of 65,536 environments"),
])
def test_impossible_settings_are_refused_before_any_work(banks, tmp_path, section, key, value, message):
    change = {section: {key: value}} if section else {key: value}
    one_line_error(train("--config", write_config(tmp_path / "c.yaml", banks, **change), "--out", tmp_path / "run"),
                   message)
    assert not (tmp_path / "run").exists()


def test_a_setting_given_twice_and_envs_beyond_the_cap(config, tmp_path):
    (tmp_path / "dup.yaml").write_text("envs: 6\n" + config.read_text())
    one_line_error(train("--config", tmp_path / "dup.yaml", "--out", tmp_path / "run"),
                   f"training config '{tmp_path / 'dup.yaml'}' sets 'envs' twice (lines 1 and ")
    one_line_error(train("--config", config, "--envs", 100_000_000, "--out", tmp_path / "run"),
                   "is over the limit of 65,536 environments")
    assert not (tmp_path / "run").exists()


def test_a_refusal_comes_before_the_progress_bar(config, reference):
    r = train("--config", config, "--out", reference)
    one_line_error(r, "already exists: choose another --out or pass --force")
    assert r.stderr.startswith("error: ")  # nothing of a bar before it


# --- export-policy writes exports, and only over exports -----------------------------------------------------
def test_export_outputs(reference, tmp_path):
    ckpt = reference / "checkpoints" / "latest.pt"
    side = tmp_path / "p.pt.json"
    side.write_text("mine")
    one_line_error(invoke("export-policy", ckpt, "--format", "torchscript", "--out", tmp_path / "p.pt"),
                   f"policy export '{side}' already exists")
    assert side.read_text() == "mine" and not (tmp_path / "p.pt").exists()
    one_line_error(invoke("export-policy", ckpt, "--format", "torchscript", "--out", tmp_path / "p.pt", "--force"),
                   f"'{side}' is not a policy export: refusing to replace it")
    assert side.read_text() == "mine" and not (tmp_path / "p.pt").exists()
    # a checkpoint named X.pt.json is the sidecar of --out X.pt
    shutil.copy(ckpt, tmp_path / "X.pt.json")
    data = (tmp_path / "X.pt.json").read_bytes()
    one_line_error(invoke("export-policy", tmp_path / "X.pt.json", "--format", "torchscript", "--out",
                          tmp_path / "X.pt", "--force"), "is the input")
    assert (tmp_path / "X.pt.json").read_bytes() == data and not (tmp_path / "X.pt").exists()
    # --force replaces exports only
    run = tmp_path / "run"
    shutil.copytree(reference, run)
    latest = (run / "checkpoints" / "latest.pt").read_bytes()
    one_line_error(invoke("export-policy", ckpt, "--format", "torchscript", "--out", run / "checkpoints" / "latest.pt",
                          "--force"), "is not a policy export: refusing to replace it")
    assert (run / "checkpoints" / "latest.pt").read_bytes() == latest
    (tmp_path / "metadata.onnx").write_text('{"precious": 1}')
    one_line_error(invoke("export-policy", ckpt, "--out", tmp_path / "metadata.onnx", "--force"),
                   "is not a policy export")
    assert (tmp_path / "metadata.onnx").read_text() == '{"precious": 1}'
    # named for the format
    one_line_error(invoke("export-policy", ckpt, "--format", "torchscript", "--out", tmp_path / "x.onnx"),
                   "torchscript exports are named *.pt: name it so, or give --format onnx")
    one_line_error(invoke("export-policy", ckpt, "--out", tmp_path / "p.txt"), "onnx exports are named *.onnx")
    assert not (tmp_path / "x.onnx").exists() and not (tmp_path / "p.txt").exists()
    # an export is replaced with --force, the file and its sidecar together
    for _ in range(2):
        r = invoke("export-policy", ckpt, "--format", "torchscript", "--out", tmp_path / "q.pt", "--force")
        assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "q.pt.json").read_text())["checkpoint_iteration"] == 4
    for _ in range(2):
        r = invoke("export-policy", ckpt, "--out", tmp_path / "q.onnx", "--force")
        assert r.exit_code == 0, r.output
    one_line_error(invoke("export-policy", ckpt, "--out", tmp_path / "q.onnx"), "already exists")
