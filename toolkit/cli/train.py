"""Deep-RL commands: train, export-policy."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from toolkit.cli.app import VanishingProgress, command, err, say
from toolkit.cli.options import Force, Seed, Sets, Threads, TorchThreads
from toolkit.errors import AutosearchError


def train_progress() -> Progress:
    return VanishingProgress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                             TextColumn("{task.fields[info]}"), console=err, transient=False)


def check_device(device: str) -> None:
    import torch

    if device == "cpu":
        return
    if not (device == "cuda" or device.startswith("cuda:") and device[5:].isdigit()):
        raise AutosearchError(f"--device {device!r}: use cpu or cuda (cuda:K for GPU K)")
    if not torch.cuda.is_available():
        raise AutosearchError(f"--device {device}: this torch build or machine has no CUDA GPU; use --device cpu")


@command()
def train(
    out_dir: Annotated[Optional[Path], typer.Option("--out", help="Run folder to create (e.g. runs/ppo).")] = None,
    config: Annotated[Optional[Path], typer.Option(help="Training config, e.g. data/configs/train_default.yaml.")] = None,
    iterations: Annotated[Optional[int], typer.Option(
        help="PPO iterations of the whole run: with --resume, the total to reach, counting those done (not N more, "
             "as rsl-rl's learn(N) counts).")] = None,
    envs: Annotated[Optional[int], typer.Option(help="Environments stepped together.")] = None,
    seed: Seed = None,
    warm_start: Annotated[Optional[Path], typer.Option(help="Rollout dataset for a behaviour-cloning warm start (for a frontier selector: "
                                                  "its planner's decisions, collect --decisions, in place of the "
                                                  "online clone).")] = None,
    resume: Annotated[Optional[Path], typer.Option(help="Continue this run folder from its last checkpoint.")] = None,
    time_limit: Annotated[Optional[float], typer.Option(help="Stop after this many seconds of training (with "
                                                             "--resume: the run's new total).")] = None,
    device: Annotated[str, typer.Option(help="cpu or cuda[:K] for the networks (the simulator stays on the CPU).")] = "cpu",
    settings: Sets = None,
    threads: Threads = None,
    torch_threads: TorchThreads = None,
    force: Force = False,
) -> None:
    """Train a search policy with PPO under a curriculum (optionally warm-started by
    behaviour cloning): episodes.csv, checkpoints, TensorBoard logs in a run folder.

    Example: autosearch train --config data/configs/train_smoke.yaml --out runs/smoke
    """
    import contextlib
    import io

    from toolkit.rl import distributed
    from toolkit.rl.config import load_train_config
    from toolkit.rl.run import resume_config, train_run
    from toolkit.settings import parse_sets
    from toolkit.threads import set_threads

    check_device(device)
    set_threads(threads, torch_threads)
    ranks = distributed.from_env()
    lead = ranks is None or ranks.lead  # under torchrun rank 0 alone shows progress and results
    if resume is not None:
        if out_dir is not None and Path(out_dir).resolve() != resume.resolve():
            raise AutosearchError("--resume continues its own run folder: leave out --out (or give the same folder)")
        if config is not None or envs is not None or seed is not None or warm_start is not None or settings:
            raise AutosearchError("--resume takes the run's own settings: give only --iterations, --time-limit "
                                  "(new totals), threads and device")
        cfg, ckpt = resume_config(resume, iterations, time_limit)
        out_dir = resume
    else:
        if out_dir is None:
            raise AutosearchError("give --out RUN_FOLDER (or --resume RUN_FOLDER)")
        overrides = {"iterations": iterations, "envs": envs, "seed": seed, "time_limit_s": time_limit,
                     # a dataset given here replaces a selector's online clone
                     "warm_start": {"dataset": str(warm_start), "expert_decisions": 0} if warm_start else None}
        cfg, ckpt = load_train_config(config, overrides, parse_sets(settings)), None
    quiet = io.StringIO()  # rsl-rl prints its models: keep stdout for results
    bar = train_progress()
    task = bar.add_task("train", total=cfg.iterations, completed=int(ckpt["iter"]) if ckpt else 0, info="")

    def on_iteration(s) -> None:
        speed = "" if math.isnan(s.search_speed) else f"{s.search_speed:.2f} m²/s"
        bar.update(task, completed=s.iteration, info=f"{s.steps_per_s:,.0f} env-steps/s  {speed}  level "
                                                      f"{s.level:.2f}  episodes {s.episodes:,}")

    def on_bc(epoch: int, batch: int, loss: float) -> None:
        bar.update(task, info=f"warm start: epoch {epoch + 1}, batch {batch}, loss {loss:.3f}")

    # the bar appears once every refusal has passed, so a refusal is the one line printed
    with contextlib.ExitStack() as shown, contextlib.redirect_stdout(quiet):
        result = train_run(cfg, out_dir, force=force, resume=ckpt, device=device, on_iteration=on_iteration if lead else None,
                           on_bc=on_bc, on_start=lambda: shown.enter_context(bar) if lead else None)
    if not lead:
        return
    if result.bc is not None:
        b = result.bc
        agreement = f", agreement with the planner {b.agreement:.1%}" if hasattr(b, "agreement") else ""
        unit = "decisions" if hasattr(b, "agreement") else "transitions"
        say(f"warm start: {b.transitions:,} {unit} in {b.seconds:.0f} s, actor loss "
            f"{b.actor_loss[0]:.3f} -> {b.actor_loss[-1]:.3f}{agreement}")
    say(f"{result.status}: {result.iterations} iterations, {result.env_steps:,} env-steps, {result.episodes:,} "
        f"episodes in {result.wall_s:.0f} s -> {result.path}")


@command(name="export-policy")
def export_policy(
    checkpoint: Annotated[Path, typer.Argument(help="Checkpoint (.pt) or training run folder.")],
    out_file: Annotated[Path, typer.Option(
        "--out", help="File to write: NAME.onnx (onnx) or NAME.pt (torchscript, with NAME.pt.json beside it).")],
    fmt: Annotated[str, typer.Option("--format", help="onnx or torchscript.")] = "onnx",
    safety_stop: Annotated[Optional[bool], typer.Option(
        "--safety-stop/--no-safety-stop",
        help="Put the LiDAR safety stop in the file (as --method ppo-safe), or drop it from a policy trained behind "
             "it. Default: the stop where the policy was trained with one (as --method ppo).")] = None,
    force: Force = False,
) -> None:
    """Export the deterministic policy to run outside this toolkit (e.g. on a ROS robot):
    its inputs are the observation as the Gymnasium env returns it and datasets store it
    (last_action, lidar, map and searched as uint8 codes, time; a guided policy's guide),
    its output the action the env takes, (v m/s, w rad/s), safety stop included where the
    policy has one. A recurrent policy also takes its memory and returns the next (zeros at
    an episode's start). The file's doc_string and metadata (ONNX) or JSON sidecar
    (TorchScript) say the same.

    Example: autosearch export-policy runs/ppo/checkpoints/latest.pt --format onnx --out policy.onnx
    """
    from toolkit.rl.export import export_policy as run_export

    info = run_export(checkpoint, out_file, fmt, safety_stop, force)
    inputs = ", ".join(f"{k} {v['dtype']} {v['shape']}" for k, v in info["inputs"].items())
    if "selector" in info:
        say(f"wrote {out_file} ({fmt}): a frontier selector; inputs {inputs}; output {info['output']['shape']} "
            f"{info['output']['meaning']}")
        return
    memory = " (memory: zeros at an episode's start)" if info["memory"] else ""
    stop = "with the safety stop" if info["safety_stop"] else "without a safety stop"
    say(f"wrote {out_file} ({fmt}): inputs {inputs}{memory}; output action {info['output']['shape']} "
        f"{info['output']['meaning']}, {stop}")
