"""autosearch command line: thin typer commands over the toolkit.

Each command parses options, calls library functions, shows progress on stderr and
results on stdout. A ``AutosearchError`` (bad file, bad option) is printed as one line
and exits with status 1; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from toolkit.errors import AutosearchError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Autonomous search by mobile robots: worlds, simulator, frontier baselines, deep RL.",
)
# Not a terminal (pipes, CI logs): wide enough that tables do not wrap.
out = Console(width=None if sys.stdout.isatty() else 160)
err = Console(stderr=True)
_state = {"debug": False}

# The shared folder sits beside the repository (../shared from the repo root).
DEFAULT_SUBT_DIR = Path(__file__).resolve().parent.parent / "shared" / "subt"


@app.callback()
def _main(debug: Annotated[bool, typer.Option(help="Show full tracebacks on errors.")] = False) -> None:
    _state["debug"] = debug


def guarded(fn):
    """Wrap a command so that project errors print one line and exit 1."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except AutosearchError as exc:
            if _state["debug"]:
                raise
            err.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
            raise typer.Exit(1) from None
        except KeyboardInterrupt:
            err.print("interrupted: no output was written for the unfinished step")
            raise typer.Exit(130) from None

    return wrapper


def command(fn, group: typer.Typer = app, name: str | None = None):
    """Register ``fn`` as a guarded command of ``group`` (named after the function)."""
    return group.command(name=name or fn.__name__.replace("_", "-"))(guarded(fn))


def _progress() -> Progress:
    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("{task.fields[last]}"),
        console=err,
        transient=False,
    )


def _refuse_existing(path: Path, force: bool) -> None:
    if path.exists() and not force:
        raise AutosearchError(f"{str(path)!r} already exists: pass --force to replace it (or --append where offered)")


def _parse_pose(text: Optional[str]) -> Optional[tuple[float, float, float]]:
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (2, 3):
        raise AutosearchError(f"--start {text!r} is not X,Y or X,Y,YAW (metres, radians)")
    return (values[0], values[1], values[2] if len(values) == 3 else 0.0)


@command
def gen_worlds(
    out_file: Annotated[Path, typer.Option("--out", help="World bank to write (.h5).")],
    kind: Annotated[str, typer.Option(help="tunnel, urban or mixed (alternating).")] = "mixed",
    count: Annotated[int, typer.Option(help="Number of worlds.")] = 16,
    seed: Annotated[int, typer.Option(help="Seed; same arguments give an identical file.")] = 0,
    difficulty: Annotated[str, typer.Option(help="Difficulty range LO..HI in [0, 1], spread evenly.")] = "0..1",
    size: Annotated[float, typer.Option(help="World side in metres (40 to 300).")] = 300.0,
    resolution: Annotated[float, typer.Option(help="Metres per cell.")] = 0.5,
    split: Annotated[str, typer.Option(help="Label the worlds train or test ('' for none).")] = "",
    preview: Annotated[Optional[Path], typer.Option(help="Folder for PNG previews.")] = None,
    force: Annotated[bool, typer.Option(help="Replace an existing --out file.")] = False,
) -> None:
    """Generate procedural tunnel/urban worlds into a world bank.

    Example: autosearch gen-worlds --kind tunnel --count 16 --seed 7 --difficulty 0..1 --size 300 --out tunnels.h5
    """
    from toolkit.atomic import check_output_path
    from toolkit.worldgen.bank import WorldBank
    from toolkit.worldgen.generate import check_args, generate_worlds, parse_range

    check_output_path(out_file)
    _refuse_existing(out_file, force)
    lo_hi = parse_range(difficulty)
    check_args(kind, count, seed, size, resolution, split)
    with _progress() as bar:
        task = bar.add_task(f"generating {kind} worlds", total=count, last="")
        worlds = generate_worlds(
            kind, count, seed, lo_hi, size, resolution, split=split,
            on_world=lambda w: bar.update(task, advance=1, last=w.name),
        )
    WorldBank(worlds).save(out_file)
    out.print(f"wrote {len(worlds)} worlds to {out_file}")
    if preview is not None:
        _write_previews(worlds, preview)


def _write_previews(worlds, folder: Path) -> None:
    from toolkit.worldgen.preview import write_previews

    paths = write_previews(worlds, folder)
    out.print(f"wrote {len(paths)} previews to {folder}")


def _import_one(path: Path, resolution: Optional[float], name: Optional[str], start, catalog: Optional[Path]):
    suffix = path.suffix.lower()
    if not path.exists():
        raise AutosearchError(f"{str(path)!r} not found: check the path")
    if suffix in (".yaml", ".yml"):
        from toolkit.worldgen.rosmap import import_ros_map

        return import_ros_map(path, 0.5 if resolution is None else resolution, name=name, start=start)
    if suffix in (".png", ".pgm"):
        from toolkit.worldgen.rosmap import import_image

        if resolution is None:
            raise AutosearchError(f"{str(path)!r} is a plain image: give its metres per pixel with --resolution")
        return import_image(path, resolution, name=name, start=start)
    if suffix == ".sdf":
        from toolkit.worldgen.subt import import_subt

        if start is not None:
            raise AutosearchError("--start is not used for SubT worlds: they start at the staging area")
        return import_subt(path, catalog, 0.5 if resolution is None else resolution, name=name)
    raise AutosearchError(f"cannot import {str(path)!r}: give a map_server .yaml, a .png/.pgm image or a SubT .sdf")


@command
def import_world(
    path: Annotated[Path, typer.Argument(help="A ROS map .yaml, a plain .png/.pgm, or a SubT .sdf.")],
    out_file: Annotated[Path, typer.Option("--out", help="World bank to write (.h5).")],
    resolution: Annotated[
        Optional[float],
        typer.Option(help="Target m per cell for .yaml/.sdf (default 0.5); m per pixel for a plain image (required)."),
    ] = None,
    name: Annotated[Optional[str], typer.Option(help="World name (default: the file stem).")] = None,
    start: Annotated[Optional[str], typer.Option(help="Preferred start X,Y[,YAW] for maps and images.")] = None,
    catalog: Annotated[Optional[Path], typer.Option(help="SubT tile catalog (default: beside the worlds folder).")] = None,
    append: Annotated[bool, typer.Option(help="Add to an existing bank instead of creating one.")] = False,
    force: Annotated[bool, typer.Option(help="Replace an existing --out file.")] = False,
    preview: Annotated[Optional[Path], typer.Option(help="Folder for a PNG preview.")] = None,
) -> None:
    """Import a map, image or SubT tile world into a world bank.

    Example: autosearch import-world ../shared/subt/worlds/urban_circuit_practice_03.sdf --out subt.h5 --append
    """
    from toolkit.atomic import check_output_path
    from toolkit.worldgen.bank import WorldBank

    check_output_path(out_file)
    if not append:
        _refuse_existing(out_file, force)
    world = _import_one(path, resolution, name, _parse_pose(start), catalog)
    if append:
        bank = WorldBank.append_to(out_file, [world])
        out.print(f"added {world.name!r} to {out_file} ({len(bank)} worlds)")
    else:
        WorldBank([world]).save(out_file)
        out.print(f"wrote {world.name!r} to {out_file}")
    w, h = world.size_m
    out.print(f"{world.name}: {w:.1f} x {h:.1f} m, free {world.free_area_m2:,.1f} m², reachable {world.reachable_area_m2:,.1f} m²")
    if "dot_check" in world.provenance:
        dot = world.provenance["dot_check"]
        out.print(f"tiles {world.provenance.get('tiles')}, .dot edges joined {dot.get('edges_joined')}/{dot.get('edges')}")
    if preview is not None:
        _write_previews([world], preview)


def _source(entry: dict) -> str:
    prov = entry.get("provenance", {})
    if "generator" in prov:
        return f"{prov['generator']} seed {prov.get('seed')}"
    return str(prov.get("source", "?"))


@command
def worlds(
    bank_file: Annotated[Path, typer.Argument(help="World bank (.h5).")],
    preview: Annotated[Optional[Path], typer.Option(help="Folder for PNG previews of every world.")] = None,
) -> None:
    """List the worlds of a bank (reads no grid unless --preview).

    Example: autosearch worlds data/worlds/subt.h5 --preview previews/
    """
    from toolkit.worldgen.bank import WorldBank

    index = WorldBank.index(bank_file)
    table = Table(title=f"{bank_file} ({len(index)} worlds)")
    for col in ("name", "kind", "split", "size (m)", "free (m²)", "reachable (m²)", "difficulty", "source"):
        table.add_column(col, justify="right" if col in ("free (m²)", "reachable (m²)", "difficulty") else "left")
    for e in index:
        rows, cols = e["shape"]
        res = e["resolution"]
        table.add_row(
            e["name"], e["kind"], e.get("split", ""), f"{cols * res:.1f} x {rows * res:.1f}",
            f"{e['free_area_m2']:,.0f}", f"{e['reachable_area_m2']:,.0f}", f"{e['difficulty']:.2f}", _source(e),
        )
    out.print(table)
    if preview is not None:
        _write_previews(list(WorldBank.load(bank_file)), preview)


@command
def default_worlds(
    out_dir: Annotated[Path, typer.Option("--out", help="Folder for subt.h5 and procedural.h5.")] = Path("data/worlds"),
    subt_dir: Annotated[Path, typer.Option(help="Folder with the SubT worlds/ and tile_catalog.json.")] = DEFAULT_SUBT_DIR,
    preview: Annotated[Optional[Path], typer.Option(help="Folder for PNG previews.")] = None,
) -> None:
    """Build the default world banks (SubT courses and the procedural train/test bank).

    Example: autosearch default-worlds --out data/worlds --preview outputs/previews
    """
    from toolkit.worldgen.defaults import build_default_worlds, default_world_count

    out_dir.mkdir(parents=True, exist_ok=True)
    with _progress() as bar:
        task = bar.add_task("building default worlds", total=default_world_count(), last="")
        banks = build_default_worlds(out_dir, subt_dir, on_world=lambda w: bar.update(task, advance=1, last=w.name))
    for file, bank in banks.items():
        out.print(f"wrote {len(bank)} worlds to {out_dir / file}")
        if preview is not None:
            _write_previews(list(bank), preview / Path(file).stem)


@command
def view(
    bank_file: Annotated[Path, typer.Argument(help="World bank (.h5).")],
    world: Annotated[str, typer.Option(help="Name of the world in the bank.")],
    out_file: Annotated[Path, typer.Option("--out", help=".png (last frame) or .gif (the episode).")],
    policy: Annotated[str, typer.Option(help="random, camera-frontier, map-frontier, oracle-camera-frontier, oracle-map-frontier.")] = "random",
    alpha: Annotated[float, typer.Option(help="Frontier planners' alpha (cost weight) in [0, 1].")] = 0.5,
    steps: Annotated[Optional[int], typer.Option(help="Steps to run (default: a whole episode).")] = None,
    every: Annotated[int, typer.Option(help="GIF: one frame every this many steps.")] = 5,
    beams: Annotated[int, typer.Option(help="LiDAR beams.")] = 36,
    seed: Annotated[int, typer.Option(help="Seed of the policy and the sim.")] = 0,
    force: Annotated[bool, typer.Option(help="Replace an existing --out file.")] = False,
) -> None:
    """Draw an episode: searched area (magenta), last LiDAR scan (green), path (blue).

    Example: autosearch view data/worlds/subt.h5 --world urban_circuit_practice_03 --steps 400 --out episode.gif
    """
    from toolkit.atomic import check_output_path
    from toolkit.sim.config import SimConfig
    from toolkit.frontier.policy import check_alpha_range
    from toolkit.sim.policies import make_policy, method_names
    from toolkit.sim.render import save_recording
    from toolkit.sim.replay import record_episode
    from toolkit.worldgen.bank import WorldBank

    check_output_path(out_file)
    _refuse_existing(out_file, force)
    if out_file.suffix.lower() not in (".png", ".gif"):
        raise AutosearchError(f"--out {str(out_file)!r}: give a .png (last frame) or .gif (animation) file")
    if policy not in method_names():
        raise AutosearchError(f"unknown policy {policy!r}: use one of {', '.join(method_names())}")
    check_alpha_range(alpha, alpha)
    if steps is not None and steps < 1 or every < 1:
        raise AutosearchError("--steps and --every must be at least 1")
    w = WorldBank.load(bank_file, names=[world])[0]
    config = SimConfig(lidar_beams=beams)
    rec = record_episode(w, config, lambda sim: make_policy(policy, sim, (alpha, alpha), seed), steps=steps,
                         every=every, seed=seed)
    t = (len(rec.poses) - 1) * config.dt
    title = f"{w.name}, {policy}: {rec.searched_m2:,.0f} m² searched in {t:.0f} s" + (" (collision)" if rec.terminated else "")
    save_recording(out_file, rec, title)
    out.print(f"wrote {out_file}: {title}")


@command
def eval(  # noqa: A001 - the command's name
    out_dir: Annotated[Path, typer.Option("--out", help="Run directory to create.")],
    method: Annotated[str, typer.Option(help="camera-frontier, map-frontier, oracle-camera-frontier, oracle-map-frontier or random.")] = "camera-frontier",
    alpha: Annotated[Optional[float], typer.Option(help="Fixed alpha in [0, 1].")] = None,
    alpha_range: Annotated[Optional[tuple[float, float]], typer.Option(help="Draw alpha per episode uniformly from LO HI.")] = None,
    config: Annotated[Optional[Path], typer.Option(help="Protocol file, e.g. data/configs/paper.yaml.")] = None,
    worlds: Annotated[Optional[Path], typer.Option(help="World bank (default data/worlds/subt.h5).")] = None,
    world: Annotated[Optional[list[str]], typer.Option(help="World name (repeat for several; default all).")] = None,
    episodes: Annotated[Optional[int], typer.Option(help="Episodes per world.")] = None,
    envs: Annotated[Optional[int], typer.Option(help="Environments stepped together.")] = None,
    seed: Annotated[Optional[int], typer.Option(help="Seed.")] = None,
    threads: Annotated[Optional[int], typer.Option(help="numba threads (default: numba's).")] = None,
    force: Annotated[bool, typer.Option(help="Replace an existing run directory.")] = False,
) -> None:
    """Evaluate a method: episodes.csv, curves.h5 and manifest.json in a run directory.

    Example: autosearch eval --config data/configs/paper.yaml --method camera-frontier --out runs/cfe
    """
    from toolkit.evaluate.config import build_config, load_protocol
    from toolkit.evaluate.rundir import check_run_dir, write_run
    from toolkit.evaluate.runner import run_eval
    from toolkit.worldgen.bank import WorldBank

    if alpha is not None and alpha_range is not None:
        raise AutosearchError("give --alpha or --alpha-range, not both")
    settings = load_protocol(config, method) if config is not None else {}
    overrides = {"worlds": str(worlds) if worlds else None, "world_names": world or None, "episodes": episodes,
                 "envs": envs, "seed": seed,
                 "alpha_range": (alpha, alpha) if alpha is not None else alpha_range}
    settings.update({k: v for k, v in overrides.items() if v is not None})
    cfg = build_config(method, settings)
    check_run_dir(out_dir, force)
    if threads is not None:
        import numba

        if not 1 <= threads <= numba.config.NUMBA_NUM_THREADS:
            raise AutosearchError(f"--threads must be in 1..{numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(threads)
    bank = WorldBank.load(cfg.worlds, names=list(cfg.world_names) or None)
    total = cfg.episodes * len(bank)
    with _progress() as bar:
        task = bar.add_task(f"{cfg.method}", total=total, last="")
        result = run_eval(cfg, bank, on_episode=lambda r: bar.update(
            task, advance=1, last=f"{r['world']} {r['search_speed']:.2f} m²/s"))
    write_run(out_dir, cfg, result, force)
    _print_summary(result.rows, f"{cfg.method} -> {out_dir}")
    out.print(f"{result.env_steps:,} env-steps in {result.seconds:.1f} s ({result.env_steps / result.seconds:,.0f} env-steps/s)")


def _print_summary(rows: list[dict], title: str) -> None:
    import numpy as np

    table = Table(title=title)
    for col in ("world", "episodes", "speed mean (m²/s)", "speed max", "coverage mean", "collisions", "exhausted"):
        table.add_column(col, justify="left" if col == "world" else "right")
    for name in dict.fromkeys(r["world"] for r in rows):
        sel = [r for r in rows if r["world"] == name]
        speed = np.array([r["search_speed"] for r in sel])
        table.add_row(name, str(len(sel)), f"{speed.mean():.2f}", f"{speed.max():.2f}",
                      f"{np.mean([r['coverage'] for r in sel]):.3f}", str(sum(r["collisions"] for r in sel)),
                      str(sum(r["exhausted"] for r in sel)))
    out.print(table)


bench_app = typer.Typer(help="Speed benchmarks that print their figures.", no_args_is_help=True)
app.add_typer(bench_app, name="bench")


def bench_sim(
    envs: Annotated[str, typer.Option(help="Comma-separated batch sizes.")] = "64,256,1024,4096",
    beams: Annotated[str, typer.Option(help="Comma-separated LiDAR beam counts.")] = "36,180",
    threads: Annotated[str, typer.Option(help="Comma-separated numba thread counts.")] = "1,2",
    steps: Annotated[int, typer.Option(help="Steps per timed run.")] = 50,
    repeats: Annotated[int, typer.Option(help="Timed runs per setting (the median is reported).")] = 5,
    crop_size: Annotated[int, typer.Option(help="Map crop side in cells (0: no crops).")] = 32,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
    compile_time: Annotated[bool, typer.Option("--compile/--no-compile", help="Also time JIT compilation (fresh interpreters).")] = True,
) -> None:
    """Env-steps/s of the simulator on 300 m worlds, memory per env, JIT compile time.

    Example: autosearch bench sim --envs 1024 --beams 36,180 --threads 2
    """
    _bench_sim(envs, beams, threads, steps, repeats, crop_size, as_json, compile_time)


command(bench_sim, bench_app, "sim")


def bench_frontier(
    worlds: Annotated[Path, typer.Option(help="World bank.")] = Path("data/worlds/procedural.h5"),
    world: Annotated[Optional[list[str]], typer.Option(help="World names (default: a 300 m tunnel and urban test world).")] = None,
    steps: Annotated[int, typer.Option(help="Steps of the timed episode.")] = 1000,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
) -> None:
    """Time of one planning decision (median over an episode, one thread) per method.

    Example: autosearch bench frontier --worlds data/worlds/subt.h5 --world urban_circuit_practice_03
    """
    import json

    from toolkit.frontier.bench import run_bench
    from toolkit.worldgen.bank import WorldBank

    if world:
        bank = list(WorldBank.load(worlds, names=world))
    else:
        big = [w for w in WorldBank.load(worlds, split="test") if w.shape == (600, 600)]
        bank = [next(w for w in big if w.kind == k) for k in ("tunnel", "urban") if any(w.kind == k for w in big)]
        if not bank:
            raise AutosearchError(f"no 600 x 600-cell test worlds in {str(worlds)!r}: pass --world")
    rows = run_bench(bank, steps=steps)
    if as_json:
        out.print_json(json.dumps(rows))
        return
    table = Table(title="one planning decision (Dijkstra + candidates + choice), 1 thread")
    for col in ("world", "cells", "method", "decisions", "median ms", "p90 ms"):
        table.add_column(col, justify="left" if col in ("world", "method") else "right")
    for r in rows:
        table.add_row(r["world"], f"{r['cells']:,}", r["method"], str(r["decisions"]), f"{r['median_ms']:.2f}",
                      f"{r['p90_ms']:.2f}")
    out.print(table)


command(bench_frontier, bench_app, "frontier")


def _int_list(text: str, what: str) -> list[int]:
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        values = []
    if not values or min(values) < 1:
        raise AutosearchError(f"--{what} {text!r} must be comma-separated positive integers")
    return values


def _bench_sim(envs, beams, threads, steps, repeats, crop_size, as_json, compile_time) -> None:
    import json

    from toolkit.sim.bench import run_bench

    if steps < 1 or repeats < 1 or crop_size < 0:
        raise AutosearchError("--steps and --repeats must be at least 1, --crop-size at least 0")
    with _progress() as bar:
        ns, bs, ts = _int_list(envs, "envs"), _int_list(beams, "beams"), _int_list(threads, "threads")
        task = bar.add_task("timing", total=len(ns) * len(bs) * len(ts), last="")
        result = run_bench(ns, bs, ts, steps, repeats, crop_size, compile_time,
                           on_row=lambda r: bar.update(task, advance=1, last=f"N={r['num_envs']} beams={r['beams']}"))
    if as_json:
        out.print_json(json.dumps(result))
        return
    table = Table(title=f"BatchSim.step, random actions, 300 m worlds, crops {crop_size}x{crop_size} "
                        f"(median of {repeats} x {steps} steps)")
    for col in ("N", "beams", "threads", "env-steps/s"):
        table.add_column(col, justify="right")
    for r in result["rows"]:
        table.add_row(str(r["num_envs"]), str(r["beams"]), str(r["threads"]), f"{r['env_steps_per_s']:,.0f}")
    out.print(table)
    out.print(f"memory per env on a 600 x 600-cell world: {result['bytes_per_env_600x600']:,} bytes "
              f"(4096 envs: {4096 * result['bytes_per_env_600x600'] / 2**30:.2f} GiB)")
    out.print(f"numba threading layer: {result['threading_layer']}")
    if "compile_s" in result:
        c = result["compile_s"]
        out.print(f"JIT compile + first step: cold {c['cold']:.1f} s, cached {c['cached']:.1f} s")


# --- rollout datasets (toolkit/dataset) -------------------------------------------------
def _set_threads(threads: Optional[int]) -> None:
    if threads is not None:
        import numba

        if not 1 <= threads <= numba.config.NUMBA_NUM_THREADS:
            raise AutosearchError(f"--threads must be in 1..{numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(threads)


@command
def collect(
    out_dir: Annotated[Path, typer.Option("--out", help="Dataset folder to create (e.g. datasets/cfe-v0).")],
    method: Annotated[str, typer.Option(help="camera-frontier, map-frontier, oracle-camera-frontier, oracle-map-frontier or random.")] = "camera-frontier",
    alpha: Annotated[Optional[float], typer.Option(help="Fixed alpha in [0, 1].")] = None,
    alpha_range: Annotated[Optional[tuple[float, float]], typer.Option(help="Draw alpha per episode uniformly from LO HI.")] = None,
    config: Annotated[Optional[Path], typer.Option(help="Protocol file (e.g. data/configs/paper.yaml): worlds, sim, alpha range; its episodes are per world.")] = None,
    worlds: Annotated[Optional[Path], typer.Option(help="World bank (default data/worlds/subt.h5).")] = None,
    world: Annotated[Optional[list[str]], typer.Option(help="World name (repeat for several; default all), used round-robin.")] = None,
    episodes: Annotated[Optional[int], typer.Option(help="Episodes of the whole run (all shards together).")] = None,
    envs: Annotated[Optional[int], typer.Option(help="Environments stepped together (does not change the episodes).")] = None,
    seed: Annotated[Optional[int], typer.Option(help="Seed of the run.")] = None,
    shard: Annotated[str, typer.Option(help="I/M: collect the I-th of M blocks of the run's episodes.")] = "0/1",
    max_steps: Annotated[Optional[int], typer.Option(help="Steps per episode (default the config's, 1000).")] = None,
    dataset_id: Annotated[Optional[str], typer.Option(help="namespace/name-vN (default autosearch/<folder name>).")] = None,
    description: Annotated[Optional[str], typer.Option(help="Human description stored in the metadata.")] = None,
    author: Annotated[Optional[list[str]], typer.Option(help="Author (repeatable), shown by 'minari list'.")] = None,
    threads: Annotated[Optional[int], typer.Option(help="numba threads (default: numba's).")] = None,
    force: Annotated[bool, typer.Option(help="Replace an existing dataset folder.")] = False,
) -> None:
    """Collect rollouts of a policy into a dataset folder (Minari layout, HDF5).

    Every finished episode is on disk at once: a killed run keeps them.

    Example: autosearch collect --method camera-frontier --alpha-range 0.25 0.75 --worlds data/worlds/subt.h5 --episodes 64 --envs 16 --seed 0 --out datasets/cfe-v0
    """
    from toolkit.dataset.collect import build_collect_config, collect as run_collect, parse_shard
    from toolkit.dataset.writer import check_folder
    from toolkit.worldgen.bank import WorldBank

    if alpha is not None and alpha_range is not None:
        raise AutosearchError("give --alpha or --alpha-range, not both")
    overrides = {"worlds": str(worlds) if worlds else None, "world_names": world or None, "episodes": episodes,
                 "envs": envs, "seed": seed, "shard": parse_shard(shard), "max_steps": max_steps,
                 "alpha_range": (alpha, alpha) if alpha is not None else alpha_range, "dataset_id": dataset_id,
                 "description": description, "author": author or None}
    cfg = build_collect_config(method, config, overrides)
    check_folder(out_dir, force)
    _set_threads(threads)
    bank = WorldBank.load(cfg.worlds, names=list(cfg.world_names) or None)
    todo = len(cfg.episode_range)
    with _progress() as bar:
        task = bar.add_task(f"collecting {cfg.method}", total=todo, last="")
        result = run_collect(cfg, bank, out_dir, force=force, on_episode=lambda a: bar.update(
            task, advance=1, last=f"{a['world']} {a['search_speed']:.2f} m²/s"))
    out.print(f"wrote {result.episodes} episodes ({result.steps:,} transitions) to {out_dir}: "
              f"{result.bytes / 1e6:.1f} MB, {result.bytes / result.steps:.0f} B/transition")
    out.print(f"{result.seconds:.1f} s ({result.steps / result.seconds:,.0f} transitions/s; writing "
              f"{result.write_seconds + result.finish_seconds:.1f} s)")


dataset_app = typer.Typer(help="Inspect, check, join and convert rollout datasets.", no_args_is_help=True)
app.add_typer(dataset_app, name="dataset")


def dataset_info(
    path: Annotated[Path, typer.Argument(help="Dataset folder.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")] = False,
) -> None:
    """Episodes, steps, size, policy, worlds and search speed of a dataset.

    Example: autosearch dataset info datasets/cfe-v0
    """
    import json

    from toolkit.dataset.info import dataset_info as info_of

    info = info_of(path)
    if as_json:
        out.print_json(json.dumps(info))
        return
    c = info["collection"]
    state = "complete" if c.get("complete") else f"incomplete ({info['episodes']} of {c.get('episodes_planned')} episodes)"
    out.print(f"{info['dataset_id']} ({info['format']}) at {info['path']}: {state}")
    out.print(info["description"], highlight=False)
    out.print(f"{info['episodes']} episodes, {info['steps']:,} transitions, {info['size_mb']:.1f} MB "
              f"({info['bytes_per_transition']:.0f} B/transition); policy {info['policy']} "
              f"alpha {info['alpha_range']}, seed {info['seed']}, shard {c.get('shard')}; sim {info['sim']}")
    table = Table(title="per world")
    for col in ("world", "episodes", "steps", "speed mean (m²/s)", "speed max", "coverage mean", "collisions"):
        table.add_column(col, justify="left" if col == "world" else "right")
    for w in info["worlds"]:
        table.add_row(w["world"], str(w["episodes"]), f"{w['steps']:,}", f"{w['speed_mean']:.2f}",
                      f"{w['speed_max']:.2f}", f"{w['coverage_mean']:.3f}", str(w["collisions"]))
    out.print(table)


command(dataset_info, dataset_app, "info")


def dataset_validate(
    path: Annotated[Path, typer.Argument(help="Dataset folder.")],
) -> None:
    """Check every rule of the format; list each problem on one line, exit 1 if any.

    Example: autosearch dataset validate datasets/cfe-v0
    """
    from toolkit.dataset.validate import validate

    report = validate(path)
    for note in report.notes:
        out.print(f"note: {note}", highlight=False, soft_wrap=True)
    for problem in report.problems:
        out.print(f"problem: {problem}", highlight=False, soft_wrap=True)
    if report.problems:
        raise AutosearchError(f"{str(path)!r} is not a valid dataset: {len(report.problems)} problem(s) listed above")
    out.print(f"{path}: valid, {report.episodes} episodes, {report.steps:,} transitions")


command(dataset_validate, dataset_app, "validate")


def dataset_merge(
    sources: Annotated[list[Path], typer.Argument(help="Dataset folders (e.g. shards).")],
    out_dir: Annotated[Path, typer.Option("--out", help="Dataset folder to create.")],
    dataset_id: Annotated[Optional[str], typer.Option(help="namespace/name-vN (default autosearch/<folder name>).")] = None,
    description: Annotated[Optional[str], typer.Option(help="Human description (default: the sources').")] = None,
    force: Annotated[bool, typer.Option(help="Replace an existing dataset folder.")] = False,
) -> None:
    """Join datasets (shards of one run in the run's order) into one, by copy.

    Example: autosearch dataset merge shards/cfe-0 shards/cfe-1 --out datasets/cfe-v0
    """
    from toolkit.dataset.merge import check_out, merge_datasets
    from toolkit.dataset.reader import RolloutReader

    check_out(out_dir, force)
    for source in sources:  # refuse what is not a dataset before showing progress
        RolloutReader(source).close()
    with _progress() as bar:
        task = bar.add_task("merging", total=None, last="")
        result = merge_datasets(sources, out_dir, dataset_id, description, force,
                                on_episode=lambda k: bar.update(task, advance=1, last=f"episode {k}"))
    how = "shards of one run, in episode order" if result.shards_of_one_run else "concatenated"
    out.print(f"merged {result.sources} datasets ({how}): {result.episodes} episodes, {result.steps:,} transitions "
              f"-> {out_dir}")


command(dataset_merge, dataset_app, "merge")


def dataset_export(
    path: Annotated[Path, typer.Argument(help="Dataset folder.")],
    out_file: Annotated[Path, typer.Option("--out", help="File to write (.h5).")],
    fmt: Annotated[str, typer.Option("--format", help="Export format: d4rl.")] = "d4rl",
    obs_layout: Annotated[str, typer.Option(help="flat: observations (N, D) float32; dict: a group per key, as stored.")] = "flat",
    next_observations: Annotated[bool, typer.Option(help="Also write next_observations.")] = True,
    force: Annotated[bool, typer.Option(help="Replace an existing --out file.")] = False,
) -> None:
    """Export to D4RL's flat layout (observations, actions, rewards, terminals, timeouts, infos/*).

    Example: autosearch dataset export --format d4rl datasets/cfe-v0 --out cfe_d4rl.h5
    """
    from toolkit.atomic import check_output_path
    from toolkit.dataset.export import export_d4rl

    if fmt != "d4rl":
        raise AutosearchError(f"unknown export format {fmt!r}: use d4rl")
    from toolkit.dataset.reader import RolloutReader

    check_output_path(out_file)
    _refuse_existing(out_file, force)
    RolloutReader(path).close()  # refuse what is not a dataset before showing progress
    with _progress() as bar:
        task = bar.add_task("exporting", total=None, last="")
        result = export_d4rl(path, out_file, obs_layout, next_observations,
                             on_episode=lambda k: bar.update(task, advance=1, last=f"episode {k}"))
    out.print(f"wrote {result.rows:,} rows of {result.episodes} episodes to {out_file} ({result.bytes / 1e6:.1f} MB)")


command(dataset_export, dataset_app, "export")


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
    threads: Annotated[Optional[int], typer.Option(help="numba threads (default: numba's).")] = None,
    keep: Annotated[Optional[Path], typer.Option(help="Keep the collected dataset in this folder.")] = None,
    read: Annotated[Optional[Path], typer.Option(help="Only time shuffled reads of this existing dataset.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
) -> None:
    """Collection and write throughput, bytes per transition, shuffled mini-batch reads.

    Example: autosearch bench dataset --episodes 32 --envs 16 --threads 1
    """
    import json

    from toolkit.dataset.bench import read_bench, run_bench

    if min(episodes, envs, max_steps, batch_size, passes, buffer) < 1:
        raise AutosearchError("--episodes, --envs, --max-steps, --batch-size, --passes and --buffer must be at least 1")
    _set_threads(threads)
    if read is not None:
        r = read_bench(read, batch_size, passes, buffer)
        if as_json:
            out.print_json(json.dumps(r))
            return
        table = Table(title=f"shuffled reads of {read} ({r['read_dataset_transitions']:,} transitions, "
                            f"batches of {batch_size}, buffer {buffer:,}, {passes} passes)")
        table.add_column("reader")
        table.add_column("transitions/s", justify="right")
        for name, key in (("numpy, uint8 codes", "read_numpy_codes_per_s"), ("numpy, float32", "read_numpy_float_per_s"),
                          ("torch TransitionDataset, float32", "read_torch_per_s")):
            table.add_row(name, f"{r[key]:,.0f}")
        out.print(table)
        return
    names = tuple(world) if world else ("urban_circuit_practice_03",)
    alpha = (0.25, 0.75) if method != "map-frontier" else (0.0, 1.0)
    with _progress() as bar:
        task = bar.add_task(f"collecting {method}", total=episodes, last="")
        r = run_bench(str(worlds), names, method, alpha, episodes, envs, max_steps, batch_size, passes, buffer, out=keep,
                      on_episode=lambda a: bar.update(task, advance=1, last=f"{a['world']} {a['search_speed']:.2f} m²/s"))
    if as_json:
        out.print_json(json.dumps(r))
        return
    table = Table(title=f"dataset: {r['method']} on {', '.join(r['worlds'])}, {r['episodes']} episodes x "
                        f"{r['max_steps']} steps, {r['envs']} envs, numba threads {r['numba_threads']}, "
                        f"torch threads {r['torch_threads']}")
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


command(bench_dataset, bench_app, "dataset")


def main() -> None:  # pragma: no cover - entry for `python cli.py`
    app()


if __name__ == "__main__":
    sys.exit(main())
