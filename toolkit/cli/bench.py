"""Speed benchmarks that print their figures: bench sim, bench frontier, bench dataset."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.table import Table

from toolkit.cli.app import app, command, literal, out, print_json, progress, say
from toolkit.cli.options import Json, Sets, Threads
from toolkit.errors import AutosearchError

bench_app = typer.Typer(help="Speed benchmarks that print their figures.", no_args_is_help=True)
app.add_typer(bench_app, name="bench")


def int_list(text: str, what: str) -> list[int]:
    """Comma-separated positive integers of option ``--what``."""
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        values = []
    if not values or min(values) < 1:
        raise AutosearchError(f"--{what} {text!r} must be comma-separated positive integers")
    return values


@command(bench_app, "sim")
def bench_sim(
    envs: Annotated[str, typer.Option(help="Comma-separated batch sizes.")] = "64,256,1024,4096",
    beams: Annotated[str, typer.Option(help="Comma-separated LiDAR beam counts.")] = "36,180",
    threads: Annotated[str, typer.Option(help="Comma-separated numba thread counts.")] = "1,2",
    steps: Annotated[int, typer.Option(help="Steps per timed run.")] = 50,
    repeats: Annotated[int, typer.Option(help="Timed runs per setting (the median is reported).")] = 5,
    crop_size: Annotated[int, typer.Option(help="Map crop side in cells (0: no crops).")] = 32,
    resolution: Annotated[float, typer.Option(help="Cell size of the benchmark worlds, m (same layouts).")] = 0.5,
    as_json: Json = False,
    compile_time: Annotated[bool, typer.Option("--compile/--no-compile", help="Also time JIT compilation (fresh interpreters).")] = True,
    artifacts: Annotated[int, typer.Option(help="Artifacts per world of the second timing of each setting (0: time "
                                                "the sim without artifacts alone).")] = 20,
) -> None:
    """Env-steps/s of the simulator on 300 m worlds, without and with artifacts, memory per env, JIT compile time.

    Example: autosearch bench sim --envs 256 --beams 36 --threads 1 --resolution 0.1
    """
    import numba

    from toolkit.sim.bench import run_bench

    if steps < 1 or repeats < 1 or crop_size < 0 or artifacts < 0:
        raise AutosearchError("--steps and --repeats must be at least 1, --crop-size and --artifacts at least 0")
    if not 0.05 <= resolution <= 1.0:
        raise AutosearchError(f"--resolution {resolution}: give a cell size between 0.05 and 1 m")
    ns, bs, ts = int_list(envs, "envs"), int_list(beams, "beams"), int_list(threads, "threads")
    limit = numba.config.NUMBA_NUM_THREADS
    if max(ts) > limit:
        raise AutosearchError(f"--threads {threads!r}: this machine runs at most {limit} numba threads")
    with progress() as bar:
        task = bar.add_task("timing", total=len(ns) * len(bs) * len(ts), last="")
        result = run_bench(ns, bs, ts, steps, repeats, crop_size, compile_time,
                           on_row=lambda r: bar.update(task, advance=1, last=f"N={r['num_envs']} beams={r['beams']}"),
                           resolution=resolution, artifacts=artifacts)
    if as_json:
        print_json(result)
        return
    table = Table(title=f"BatchSim.step, random actions, 300 m worlds at {resolution:g} m, crops "
                        f"{crop_size}x{crop_size} (median of {repeats} x {steps} steps)")
    per = result["artifacts_per_world"]
    with_col = f"with {min(per)}-{max(per)} artifacts" if min(per) != max(per) else f"with {per[0]} artifacts"
    columns = ("N", "beams", "threads", "env-steps/s") + ((with_col, "ratio", "artifact cost per step") if artifacts else ())
    for col in columns:
        table.add_column(col, justify="right")
    for r in result["rows"]:
        cells = [str(r["num_envs"]), str(r["beams"]), str(r["threads"]), f"{r['env_steps_per_s']:,.0f}"]
        if artifacts:
            cells += [f"{r['env_steps_per_s_artifacts']:,.0f}", f"{r['artifact_ratio']:.3f}",
                      f"{r['artifact_us_per_step']:,.0f} µs ({100 * r['artifact_cost_fraction']:.1f} %)"]
        table.add_row(*cells)
    out.print(table)
    if artifacts:
        say("env-steps/s: N over the median step time, on the worlds without artifacts and on the same worlds with "
            "artifacts, the two sims stepped in turn; ratio: the second over the first; artifact cost: the median "
            "of the paired step-time differences")
    else:
        say("env-steps/s: N over the median step time of the sim on the worlds without artifacts, timed alone")
    say(f"memory per env on a 600 x 600-cell world: {result['bytes_per_env_600x600']:,} bytes "
              f"(4096 envs: {4096 * result['bytes_per_env_600x600'] / 2**30:.2f} GiB)")
    say(f"numba threading layer: {result['threading_layer']}")
    if "compile_s" in result:
        c = result["compile_s"]
        say(f"JIT compile + first step: cold {c['cold']:.1f} s, cached {c['cached']:.1f} s")


@command(bench_app, "frontier")
def bench_frontier(
    worlds: Annotated[Path, typer.Option(help="World bank.")] = Path("data/worlds/procedural.h5"),
    world: Annotated[Optional[list[str]], typer.Option(help="World names (default: a 300 m tunnel and urban test world).")] = None,
    steps: Annotated[int, typer.Option(help="Steps of the timed episode.")] = 1000,
    as_json: Json = False,
) -> None:
    """Time of one planning decision (median over an episode, one thread) per method.

    Example: autosearch bench frontier --worlds data/worlds/subt.h5 --world urban_circuit_practice_03
    """
    from toolkit.frontier.bench import bench_worlds, run_bench

    if steps < 1:
        raise AutosearchError("--steps must be at least 1")
    rows = run_bench(bench_worlds(worlds, world), steps=steps)
    if as_json:
        print_json(rows)
        return
    table = Table(title="one planning decision (Dijkstra + candidates + choice), 1 thread")
    for col in ("world", "cells", "method", "decisions", "median ms", "p90 ms"):
        table.add_column(col, justify="left" if col in ("world", "method") else "right")
    for r in rows:
        table.add_row(literal(r["world"]), f"{r['cells']:,}", r["method"], str(r["decisions"]), f"{r['median_ms']:.2f}",
                      f"{r['p90_ms']:.2f}")
    out.print(table)


@command(bench_app, "train")
def bench_train(
    config: Annotated[Optional[Path], typer.Option(help="Training config (default: the built-in defaults).")] = None,
    envs: Annotated[Optional[int], typer.Option(help="Environments (default: the config's).")] = None,
    iterations: Annotated[int, typer.Option(help="Timed iterations (the median is reported).")] = 5,
    threads: Threads = None,
    torch_threads: Annotated[Optional[int], typer.Option(help="torch threads (default: torch's).")] = None,
    settings: Sets = None,
    as_json: Json = False,
) -> None:
    """Env-steps/s of the full PPO loop and its split (simulator, inference, update).

    Example: autosearch bench train --config data/configs/train_default.yaml --threads 1 --torch-threads 1

    A curriculum's later level (where guided configs spend their planning time):
    --set curriculum.start_level=6 (every env starts there).
    """
    from toolkit.rl.bench import run_bench
    from toolkit.rl.config import load_train_config
    from toolkit.rl.step_parts import PARTS
    from toolkit.settings import parse_sets
    from toolkit.threads import set_threads

    if iterations < 1:
        raise AutosearchError("--iterations must be at least 1")
    set_threads(threads, torch_threads)
    cfg = load_train_config(config, {"envs": envs}, parse_sets(settings))
    r = run_bench(cfg, iterations)
    if as_json:
        print_json(r)
        return
    table = Table(title=f"PPO loop: {r['envs']} envs x {cfg.ppo.num_steps_per_env} steps per iteration, "
                        f"{r['epochs']} epochs x {r['mini_batches']} mini-batches, numba threads {r['numba_threads']}, "
                        f"torch threads {r['torch_threads']} (median of {iterations} iterations)")
    table.add_column("figure")
    table.add_column("value", justify="right")
    share = lambda key: f"{r[key + '_s']:.2f} s ({100 * r[key + '_share']:.0f} %)"  # noqa: E731
    rows = [("env-steps/s (collection + update)", f"{r['env_steps_per_s']:,.0f}")]
    if r["decisions_per_s"]:
        rows.append(("decisions/s (a step of the policy)", f"{r['decisions_per_s']:,.0f}"))
    rows.append(("the env's step" if r["parts_s"] else "simulator", share("sim")))
    for name, seconds in r["parts_s"].items():
        rows.append((f"  {PARTS[name]}", f"{seconds:.2f} s ({100 * r['parts_share'][name]:.0f} %)"))
    if r["parts_s"]:
        rows.append(("  Python between them", share("python")))
    rows += [("inference (act, store)", share("inference")), ("update", share("update")),
             ("actor / critic parameters", f"{r['actor_parameters']:,} / {r['critic_parameters']:,}")]
    for name, value in rows:
        table.add_row(name, value)
    out.print(table)


@command(bench_app, "dataset")
def bench_dataset(
    worlds: Annotated[Path, typer.Option(help="World bank.")] = Path("data/worlds/subt.h5"),
    world: Annotated[Optional[list[str]], typer.Option(help="World names (default urban_circuit_practice_03).")] = None,
    method: Annotated[str, typer.Option(help="Policy that collects.")] = "camera-frontier",
    episodes: Annotated[int, typer.Option(help="Episodes collected.")] = 32,
    envs: Annotated[int, typer.Option(help="Environments stepped together.")] = 16,
    max_steps: Annotated[int, typer.Option(help="Steps per episode.")] = 1000,
    batch_size: Annotated[int, typer.Option(help="Mini-batch size of the read benchmark.")] = 256,
    passes: Annotated[int, typer.Option(help="Read passes over the dataset per reader.")] = 2,
    buffer: Annotated[int, typer.Option(help="Transitions per shuffle buffer of the read benchmark.")] = 16384,
    threads: Threads = None,
    keep: Annotated[Optional[Path], typer.Option(help="Keep the collected dataset in this folder.")] = None,
    read: Annotated[Optional[Path], typer.Option(help="Only time shuffled reads of this existing dataset.")] = None,
    as_json: Json = False,
) -> None:
    """Collection and write throughput, bytes per transition, shuffled mini-batch reads.

    Example: autosearch bench dataset --episodes 32 --envs 16 --threads 1
    """
    from toolkit.dataset.bench import read_bench, run_bench
    from toolkit.threads import set_threads

    if min(episodes, envs, max_steps, batch_size, passes, buffer) < 1:
        raise AutosearchError("--episodes, --envs, --max-steps, --batch-size, --passes and --buffer must be at least 1")
    set_threads(threads)
    if read is not None:
        r = read_bench(read, batch_size, passes, buffer)
        if as_json:
            print_json(r)
            return
        table = Table(title=literal(f"shuffled reads of {read} ({r['read_dataset_transitions']:,} transitions, "
                            f"batches of {batch_size}, buffer {buffer:,}, {passes} passes)"))
        table.add_column("reader")
        table.add_column("transitions/s", justify="right")
        for name, key in (("numpy, uint8 codes", "read_numpy_codes_per_s"), ("numpy, float32", "read_numpy_float_per_s"),
                          ("torch TransitionDataset, float32", "read_torch_per_s")):
            table.add_row(name, f"{r[key]:,.0f}")
        out.print(table)
        return
    names = tuple(world) if world else ("urban_circuit_practice_03",)
    alpha = (0.25, 0.75) if method != "map-frontier" else (0.0, 1.0)
    with progress() as bar:
        task = bar.add_task(f"collecting {method}", total=episodes, last="")
        r = run_bench(str(worlds), names, method, alpha, episodes, envs, max_steps, batch_size, passes, buffer, out=keep,
                      on_episode=lambda a: bar.update(task, advance=1, last=f"{a['world']} {a['search_speed']:.2f} m²/s"))
    if as_json:
        print_json(r)
        return
    table = Table(title=literal(f"dataset: {r['method']} on {', '.join(r['worlds'])}, {r['episodes']} episodes x "
                                f"{r['max_steps']} steps, {r['envs']} envs, numba threads {r['numba_threads']}, "
                                f"torch threads {r['torch_threads']}"))
    table.add_column("figure")
    table.add_column("value", justify="right")
    rows = [
        ("transitions collected", f"{r['transitions']:,}"),
        ("collection (sim + planner + writing), transitions/s", f"{r['collect_per_s']:,.0f}"),
        ("1,000,000 transitions would take, minutes", f"{r['minutes_per_million']:.1f}"),
        ("writing alone (incl. consolidation), transitions/s", f"{r['write_per_s']:,.0f}"),
        ("bytes per transition on disk", f"{r['bytes_per_transition']:.0f}"),
        (f"shuffled batches of {r['batch_size']}, numpy codes, transitions/s", f"{r['read_numpy_codes_per_s']:,.0f}"),
        (f"shuffled batches of {r['batch_size']}, numpy float32, transitions/s", f"{r['read_numpy_float_per_s']:,.0f}"),
        (f"shuffled batches of {r['batch_size']}, torch TransitionDataset, transitions/s", f"{r['read_torch_per_s']:,.0f}"),
    ]
    for name, value in rows:
        table.add_row(name, value)
    out.print(table)


