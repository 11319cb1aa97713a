"""The examples a user copies run as documented (tiny budgets)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def run(*args, env=None) -> str:
    done = subprocess.run([sys.executable, *map(str, args)], cwd=ROOT, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "OMP_NUM_THREADS": "1", **(env or {})})
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_cleanrl_style_ppo_trains_on_the_registered_env():
    out = run("examples/cleanrl_ppo.py", "--iterations", 2, "--envs", 2, "--steps", 32, "--max-steps", 20)
    lines = out.splitlines()
    assert [l.split(":")[0] for l in lines] == ["iteration 1", "iteration 2"]
    assert "episodes, mean return of the last 20" in lines[-1] and " 0 episodes" not in lines[-1]


def test_minari_offline_learns_from_our_dataset_and_runs_the_recovered_env(tmp_path):
    pytest.importorskip("minari")
    from tests.dataset.conftest import SIM, corridor, two_rooms
    from toolkit.dataset.collect import collect
    from toolkit.dataset.config import CollectConfig
    from toolkit.worldgen.bank import WorldBank

    bank = tmp_path / "bank.h5"
    WorldBank([two_rooms(), corridor()]).save(bank)
    cfg = CollectConfig(method="camera-frontier", worlds=str(bank), episodes=2, envs=2, seed=1, sim=SIM)
    collect(cfg, None, tmp_path / "minari" / "autosearch" / "cfe-v0", argv=["test"])
    out = run("examples/minari_offline.py", "autosearch/cfe-v0", "--epochs", 5,
              env={"MINARI_DATASETS_PATH": str(tmp_path / "minari")})
    assert "autosearch/cfe-v0: 2 episodes, 40 transitions; behaviour-cloning loss" in out
    assert "the clone in the recovered env:" in out and "m² searched in" in out


def test_stable_baselines3_ppo_on_the_registered_env():
    pytest.importorskip("stable_baselines3")  # the sb3 extra
    out = run("examples/sb3_ppo.py", "--timesteps", 1024, "--max-steps", 20)
    assert out.startswith("SB3 PPO: 1024 steps,") and "mean return" in out
