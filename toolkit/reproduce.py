"""``autosearch reproduce``: the whole study in one folder.

Steps, each in its own subfolder of the output (a finished step is kept, so rerunning
continues where a run stopped; an interrupted training run resumes from its last
checkpoint):

1. ``worlds/``: the default banks rebuilt from their sources (byte-identical to
   ``data/worlds``);
2. ``fig7_cfe/``, ``fig7_mfe/``: the paper's frontier protocol on Urban Circuit
   Practice 03 (CFE alpha ~ U(0.25, 0.75), MFE alpha ~ U(0, 1));
3. ``datasets/cfe-train-v0/``: camera-frontier rollouts on the procedural train split;
4. ``train_warm/`` (behaviour-cloning warm start, then PPO under the curriculum),
   ``train_scratch/`` (PPO alone) and ``train_frontier/`` (a learned frontier selector,
   ``train_frontier.yaml``: a clone of camera frontier's choices, then PPO);
5. ``eval/``: PPO, PPO behind the safety stop, PPO with the frontier fallback, PPO from
   scratch, BC only, the frontier selector, CFE, MFE, both oracles and random on the
   held-out procedural test
   split and three SubT layouts, the same episodes (seed, starts) for every method;
   ``eval/train_cfe``, ``eval/train_mfe``: CFE and MFE on the train split, Fig. 8's
   references on the worlds trained on;
6. ``fig7.png``, ``fig8.png``, ``compare_*.png`` and ``REPORT.md``.

Training runs for a fixed number of iterations (no time limit), so the same budget and
seed give the same numbers on any machine (with the same thread counts).
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from toolkit.errors import AutosearchError

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "data" / "configs"


@dataclasses.dataclass(frozen=True)
class Budget:
    """How big each step of a reproduction is."""

    name: str
    fig7_episodes: int
    """Episodes per method of the paper protocol (the paper: 64)."""
    bc_episodes_per_world: int
    """Camera-frontier rollouts per train world for the warm start."""
    train_config: str
    """Training config (in data/configs)."""
    test_episodes: int
    """Episodes per world of the held-out procedural test split."""
    subt_episodes: int
    """Episodes per held-out SubT world."""
    expected: str
    """Expected duration on a 2-core machine, for the user."""
    selector: tuple[str, ...] = ()
    """Overrides of ``train_frontier.yaml`` for the frontier selector's run, as
    ``--set KEY=VALUE`` gives them."""


# Training runs for iterations: reproduce switches a config's time_limit_s off, so the
# paper budget trains train_default.yaml for its 4,000 iterations (512 envs x 32 steps:
# 65.5M env-steps a run), not for its 30 minutes. Its time is an estimate from
# ``bench train`` at one thread each; the smoke time was measured (docs/reproduce.md).
BUDGETS = {
    "smoke": Budget("smoke", 16, 1, "train_smoke.yaml", 1, 2,
                    "about 3-5 minutes on 2 cores, two 30-iteration train_smoke.yaml runs and a 10-iteration "
                    "train_frontier.yaml run",
                    ("iterations=10", "envs=32", "warm_start.expert_decisions=10", "curriculum.subt_top=false")),
    "paper": Budget("paper", 64, 4, "train_default.yaml", 8, 16,
                    "about 3-3.5 hours on 2 cores (estimated), two 4,000-iteration train_default.yaml runs and a "
                    "400-iteration train_frontier.yaml run", ("iterations=400",)),
}

#: Methods evaluated on the held-out worlds: (folder, method, checkpoint kind, label).
EVAL_METHODS = (("ppo", "ppo", "warm", None), ("ppo_safe", "ppo-safe", "warm", None),
                ("ppo_fallback", "ppo-fallback", "warm", None),
                ("ppo_scratch", "ppo", "scratch", "DRL (PPO) from scratch"), ("bc_only", "ppo", "bc", "BC only"),
                ("ppo_frontier", "ppo-frontier", "frontier", "learned frontier selector"),
                ("cfe", "camera-frontier", None, None), ("mfe", "map-frontier", None, None),
                ("oracle_cfe", "oracle-camera-frontier", None, None), ("oracle_mfe", "oracle-map-frontier", None, None),
                ("random", "random", None, None))


def _done_run(path: Path) -> bool:
    from toolkit.rundir import is_run

    return is_run(path) and (path / "episodes.csv").exists()


def check_study(budget: str, out: str | os.PathLike, seed: int = 0,
                subt_dir: str | os.PathLike | None = None) -> Budget:
    """Refuse, before any work, an unknown budget, a negative seed, a ``subt_dir``
    without the SubT worlds (where the study still has to build its worlds), and an
    ``--out`` that is not a reproduction folder of the same budget and seed."""
    from toolkit.rundir import check_output
    from toolkit.worldgen.defaults import BANK_FILES, check_subt_dir

    if budget not in BUDGETS:
        raise AutosearchError(f"--budget {budget!r}: use one of {', '.join(BUDGETS)}")
    if seed < 0:
        raise AutosearchError(f"--seed must be non-negative, got {seed}")
    out = Path(out)
    if subt_dir is not None and not all((out / "worlds" / f).is_file() for f in BANK_FILES):
        check_subt_dir(subt_dir)
    check_output(out, force=True, what="study folder")
    marker = out / "reproduce.json"
    if out.exists() and any(out.iterdir()):
        if not marker.exists():
            raise AutosearchError(f"{str(out)!r} exists and is not a reproduction folder: choose another --out")
        try:
            other = json.loads(marker.read_text())
        except (OSError, ValueError):
            other = None
        if not isinstance(other, dict):
            raise AutosearchError(f"{str(marker)!r} is not a reproduction record (damaged or edited): choose another "
                                  "--out")
        if other.get("budget") != budget:
            raise AutosearchError(f"{str(out)!r} holds a reproduction of budget {other.get('budget')!r}: choose "
                                  "another --out")
        if other.get("seed", 0) != seed:
            raise AutosearchError(f"{str(out)!r} holds a reproduction of seed {other.get('seed', 0)!r}: choose another "
                                  f"--out, or give --seed {other.get('seed', 0)!r} to continue it")
    return BUDGETS[budget]


def reproduce(budget: str, out: str | os.PathLike, subt_dir: str | os.PathLike, seed: int = 0,
              on_step: Callable[[str, str], None] | None = None, argv: list[str] | None = None,
              on_start: Callable[[Budget], None] | None = None) -> dict[str, Any]:
    """Run (or continue) the study of ``budget`` in folder ``out``, holding it for the
    study's life (a second ``reproduce`` into it is refused); return its record.
    ``on_start(budget)`` is called once every refusal has passed."""
    from toolkit.rundir import owned

    check_study(budget, out, seed, subt_dir)
    with owned(out, "study folder"):
        b = check_study(budget, out, seed, subt_dir)  # again, now that it is ours
        if on_start is not None:
            on_start(b)
        return _study(b, Path(out), subt_dir, seed, on_step or (lambda step, text: None))


def _study(b: Budget, out: Path, subt_dir, seed: int, say: Callable[[str, str], None]) -> dict[str, Any]:
    out.mkdir(exist_ok=True)
    record: dict[str, Any] = {"budget": b.name, "seed": seed, "expected": b.expected, "steps": {}}
    _write_record(out, record)
    t0 = time.perf_counter()

    def step(name: str, fn: Callable[[], Any]) -> None:
        ts = time.perf_counter()
        say(name, "running")
        fn()
        record["steps"][name] = round(time.perf_counter() - ts, 1)
        _write_record(out, record)
        say(name, f"done in {record['steps'][name]:.0f} s")

    worlds = out / "worlds"
    step("worlds", lambda: _worlds(worlds, subt_dir))
    subt, procedural = worlds / "subt.h5", worlds / "procedural.h5"
    step("fig7 runs", lambda: _fig7_runs(out, subt, b, seed))
    dataset = out / "datasets" / "cfe-train-v0"
    train = _train_config(b, procedural, subt, seed)
    step("dataset", lambda: _dataset(dataset, procedural, b, seed, train.sim))
    step("train warm start", lambda: _train(out / "train_warm", dataclasses.replace(
        train, warm_start=dataclasses.replace(train.warm_start, dataset=str(dataset)))))
    step("train from scratch", lambda: _train(out / "train_scratch", train))
    step("train frontier selector", lambda: _train(out / "train_frontier", _selector_config(b, train)))
    step("held-out evaluations", lambda: _evals(out, procedural, subt, b, train, seed, say))
    step("training-world references", lambda: _references(out, procedural, b, train, seed))
    step("figures and report", lambda: _figures(out))
    record["wall_s"] = round(time.perf_counter() - t0, 1)
    _write_record(out, record)
    return record


def _write_record(out: Path, record: dict) -> None:
    from toolkit.rundir import atomic_path

    with atomic_path(out / "reproduce.json") as tmp:
        tmp.write_text(json.dumps(record, indent=1))


def _worlds(folder: Path, subt_dir) -> None:
    from toolkit.worldgen.bank import WorldBank
    from toolkit.worldgen.defaults import BANK_FILES, build_default_worlds

    if all((folder / f).exists() for f in BANK_FILES):
        for f in BANK_FILES:
            WorldBank.index(folder / f)  # a damaged bank is refused here
        return
    folder.mkdir(exist_ok=True)
    build_default_worlds(folder, subt_dir)


def _eval(path: Path, cfg, label: str | None = None) -> None:
    from toolkit.evaluate.run import eval_run

    if _done_run(path):
        return
    eval_run(cfg, path, force=True, label=label, argv=["autosearch reproduce"])


def _fig7_runs(out: Path, subt: Path, b: Budget, seed: int) -> None:
    from toolkit.evaluate.config import eval_config

    for name, method in (("fig7_cfe", "camera-frontier"), ("fig7_mfe", "map-frontier")):
        cfg = eval_config(method, CONFIGS / "paper.yaml", {"worlds": str(subt), "episodes": b.fig7_episodes,
                                                           "seed": seed})
        _eval(out / name, cfg)


def _dataset(folder: Path, procedural: Path, b: Budget, seed: int, sim) -> None:
    """Rollouts with the training run's sensors, crops and episode length (the warm
    start refuses a dataset of other settings)."""
    from toolkit.dataset.collect import collect
    from toolkit.dataset.config import build_collect_config

    meta = folder / "data" / "metadata.json"
    started = meta.exists()
    if started and json.loads(meta.read_text()).get("collection", {}).get("complete"):
        return
    folder.parent.mkdir(exist_ok=True)
    cfg = build_collect_config("camera-frontier", CONFIGS / "bc_cfe.yaml",
                               {"worlds": str(procedural), "seed": seed, "episodes": b.bc_episodes_per_world},
                               {k: getattr(sim, k) for k in ("max_steps", "lidar_beams", "crop_size", "crop_resolution",
                                                             "crop_pooling")}
                               | {"crop_scales": list(sim.crop_scales)})
    # an interrupted collection continues from its committed episodes
    collect(cfg, cfg.load_worlds(), folder, resume=started, argv=["autosearch reproduce"])


def _train_config(b: Budget, procedural: Path, subt: Path, seed: int):
    from toolkit.rl.config import load_train_config

    return load_train_config(CONFIGS / b.train_config, {"worlds": str(procedural), "subt_worlds": str(subt),
                                                        "seed": seed, "time_limit_s": 0.0})


def _selector_config(b: Budget, train):
    """``train_frontier.yaml`` with the budget's overrides, on the study's worlds, seed
    and episode length (its evaluations share the held-out episodes of the others)."""
    from toolkit.rl.config import load_train_config
    from toolkit.settings import parse_sets

    sets = parse_sets([*b.selector, f"sim.max_steps={train.sim.max_steps}"])
    return load_train_config(CONFIGS / "train_frontier.yaml", {"worlds": train.worlds, "subt_worlds": train.subt_worlds,
                                                               "seed": train.seed, "time_limit_s": 0.0}, sets)


def _train(folder: Path, cfg) -> None:
    import contextlib
    import io

    from toolkit.rl.run import resume_config, train_run
    from toolkit.rundir import read_run

    with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints its models
        if folder.exists() and (folder / "checkpoints" / "latest.pt").exists():
            if read_run(folder).manifest.get("status") == "finished":
                return
            cfg, ckpt = resume_config(folder)
            train_run(cfg, folder, resume=ckpt, argv=["autosearch reproduce"])
        else:
            train_run(cfg, folder, force=True, argv=["autosearch reproduce"])


def _evals(out: Path, procedural: Path, subt: Path, b: Budget, train, seed: int, say) -> None:
    from toolkit.evaluate.config import eval_config

    folder = out / "eval"
    folder.mkdir(exist_ok=True)
    checkpoints = {"warm": out / "train_warm" / "checkpoints" / "latest.pt",
                   "scratch": out / "train_scratch" / "checkpoints" / "latest.pt",
                   "bc": out / "train_warm" / "checkpoints" / "bc.pt",
                   "frontier": out / "train_frontier" / "checkpoints" / "latest.pt"}
    sets = (("test", CONFIGS / "heldout_procedural.yaml", procedural, b.test_episodes),
            ("subt", CONFIGS / "heldout_subt.yaml", subt, b.subt_episodes))
    for set_name, protocol, bank, episodes in sets:
        for name, method, ckpt, label in EVAL_METHODS:
            overrides = {"worlds": str(bank), "episodes": episodes, "seed": seed + 100,
                         "checkpoint": str(checkpoints[ckpt]) if ckpt else None}
            cfg = eval_config(method, protocol, overrides, {"max_steps": train.sim.max_steps})
            say("held-out evaluations", f"{set_name}: {label or method}")
            _eval(folder / f"{set_name}_{name}", cfg, label)


def _references(out: Path, procedural: Path, b: Budget, train, seed: int) -> None:
    """CFE and MFE on the procedural train split with the training episode length: the
    horizontal references of Fig. 8 must be on the worlds the policy trained on."""
    from toolkit.evaluate.config import eval_config

    for name, method in (("cfe", "camera-frontier"), ("mfe", "map-frontier")):
        overrides = {"worlds": str(procedural), "split": "train", "episodes": b.test_episodes, "seed": seed + 200}
        cfg = eval_config(method, CONFIGS / "heldout_procedural.yaml", overrides, {"max_steps": train.sim.max_steps})
        _eval(out / "eval" / f"train_{name}", cfg)


def _figures(out: Path) -> None:
    from toolkit.analysis.compare import plot_compare
    from toolkit.analysis.fig7 import plot_fig7
    from toolkit.analysis.fig8 import plot_fig8
    from toolkit.analysis.report import write_report

    plot_fig7([out / "fig7_cfe", out / "fig7_mfe"], out / "fig7.png", force=True)
    refs = [out / "eval" / "train_cfe", out / "eval" / "train_mfe"]
    plot_fig8([out / "train_warm", out / "train_scratch", out / "train_frontier"], out / "fig8.png",
              window=_window(out), references=refs, force=True)
    for set_name in ("test", "subt"):
        plot_compare([out / "eval" / f"{set_name}_{name}" for name, *_ in EVAL_METHODS], out / f"compare_{set_name}.png",
                     force=True)
    runs = [out / "fig7_cfe", out / "fig7_mfe", out / "train_warm", out / "train_scratch", out / "train_frontier"]
    runs += [out / "eval" / f"{s}_{name}" for s in ("test", "subt") for name, *_ in EVAL_METHODS]
    (out / "report").mkdir(exist_ok=True)
    write_report(runs, out / "report" / "REPORT.md", force=True)


def _window(out: Path) -> int:
    """A rolling window of about a tenth of the shorter training run (at least 20)."""
    from toolkit.rundir import read_run

    n = min(len(read_run(out / "train_warm")), len(read_run(out / "train_scratch")))
    return max(20, n // 10)
