"""Training on 2 ranks on the CPU (gloo) under torchrun, as a user starts it: the ranks
step different envs and hold identical parameters after every update; rank 0 writes a
complete run folder with every rank's episodes; resume works under torchrun and is
refused in one process."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from tests.rl.conftest import tiny_yaml
from toolkit.rl.trainer import TRAIN_COLUMNS
from toolkit.rundir import read_run

pytestmark = pytest.mark.jit_only  # two processes stepping the simulator in Python would take minutes

ROOT = Path(__file__).resolve().parents[2]


def torchrun(*args: str, ranks: int = 2) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone", f"--nproc-per-node={ranks}",
                           *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)


def test_two_ranks_take_identical_updates_on_different_envs(banks, tmp_path):
    out = tmp_path / "run"
    r = torchrun(str(ROOT / "tests" / "rl" / "distributed_worker.py"), *map(str, banks), str(out))
    assert r.returncode == 0, r.stderr[-3000:]
    seen = [json.loads((tmp_path / f"run.rank{k}.json").read_text()) for k in (0, 1)]
    assert [s["iteration"] for s in seen[0]] == [s["iteration"] for s in seen[1]] == [1, 2, 3]
    assert [s["params"] for s in seen[0]] == [s["params"] for s in seen[1]]  # after every update
    assert len({s["params"] for s in seen[0]}) == 3  # and every update changed them
    # the job's env-steps: 6 envs x 8 steps per iteration on each of 2 ranks
    assert [s["env_steps"] for s in seen[0]] == [96, 192, 288]
    # the ranks stepped different envs (episodes of 20 steps ended by iteration 3)
    assert seen[0][-1]["mean_reward"] != seen[1][-1]["mean_reward"]
    ckpt = torch.load(out / "checkpoints" / "latest.pt", weights_only=True)
    assert ckpt["iter"] == 3 and len(ckpt["ranks"]) == 2
    assert ckpt["ranks"][0]["curriculum"]["rng"] != ckpt["ranks"][1]["curriculum"]["rng"]
    with open(out / "episodes.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(row["episode"]) for row in rows] == list(range(ckpt["infos"]["episodes"]))
    # rank 0 wrote both ranks' episodes, stamped with the job's env-steps (12 per step)
    mine = [seen[k][-1]["own_episodes"] for k in (0, 1)]
    assert min(mine) > 0 and len(rows) == sum(mine)
    assert all(int(row["env_steps"]) % 12 == 0 for row in rows)


def test_the_cli_under_torchrun_writes_and_resumes_one_run(banks, tmp_path):
    config = tiny_yaml(banks, tmp_path / "tiny.yaml")
    run = tmp_path / "run"
    r = torchrun("-m", "cli", "train", "--config", str(config), "--out", str(run))
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.count("finished:") == 1  # rank 0 alone reports
    assert "finished: 2 iterations, 240 env-steps" in r.stdout
    m = read_run(run).manifest
    assert m["status"] == "finished" and m["env_steps"] == 240
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["latest.pt", "model_000001.pt",
                                                                       "model_000002.pt"]
    assert (run / "config.yaml").exists() and any((run / "tb").iterdir())
    with open(run / "episodes.csv") as f:
        assert tuple(next(csv.reader(f))) == TRAIN_COLUMNS
    r = torchrun("-m", "cli", "train", "--resume", str(run), "--iterations", "3")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "finished: 3 iterations, 360 env-steps" in r.stdout
    # each rank went on from its own curriculum and random state, not rank 0's
    ranks = torch.load(run / "checkpoints" / "latest.pt", weights_only=True)["ranks"]
    assert ranks[0]["curriculum"]["rng"] != ranks[1]["curriculum"]["rng"]
    assert not torch.equal(ranks[0]["torch_rng"], ranks[1]["torch_rng"])
    # one process cannot take over the two ranks' curricula and random streams
    one = subprocess.run([sys.executable, "-m", "cli", "train", "--resume", str(run), "--iterations", "4"], cwd=ROOT,
                         capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert one.returncode == 1 and one.stderr.count("\n") == 1, one.stderr
    assert "was trained by 2 rank(s) and this job has 1: resume it under torchrun with 2 ranks" in one.stderr
    assert torch.load(run / "checkpoints" / "latest.pt", weights_only=True)["iter"] == 3
