"""Rollout-dataset commands: collect, and the dataset group (info, validate, merge, export)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.table import Table

from toolkit.cli.app import app, command, literal, out, print_json, progress, say
from toolkit.cli.options import (Alpha, AlphaRange, Beams, Checkpoint, Envs, Force, LidarRange, MaxSteps, Method, Plugins,
                                 Protocol, RandomStart, Seed, Sets, Split, Threads, WorldNames, Worlds, plugins_and_sets,
                                 rollout_overrides)
from toolkit.errors import AutosearchError


@command()
def collect(
    out_dir: Annotated[Path, typer.Option("--out", help="Dataset folder to create, named NAME-vN: Minari reads the "
                                                        "dataset's id from <root>/<namespace>/<name>-vN (e.g. "
                                                        "datasets/autosearch/cfe-v0).")],
    method: Method = "camera-frontier",
    alpha: Alpha = None,
    alpha_range: AlphaRange = None,
    config: Protocol = None,
    worlds: Worlds = None,
    world: WorldNames = None,
    split: Split = None,
    episodes: Annotated[Optional[int], typer.Option(help="Episodes per world, as in eval (the run, all shards "
                                                         "together, collects this many times its worlds).")] = None,
    envs: Envs = None,
    seed: Seed = None,
    shard: Annotated[str, typer.Option(help="I/M: collect the I-th of M blocks of the run's episodes.")] = "0/1",
    max_steps: MaxSteps = None,
    random_start: RandomStart = None,
    checkpoint: Checkpoint = None,
    expert: Annotated[Optional[str], typer.Option(
        help="A planner asked at every step while --method drives; its actions are stored as infos/expert_action "
             "(DAgger labels for the warm start's warm_start.extra), with the run's --alpha.")] = None,
    guide: Annotated[Optional[str], typer.Option(
        help="A frontier guide (camera-frontier or map-frontier) run beside --method; its values at every "
             "observation are stored as infos/guide, for the warm start of a guided policy (train_guided.yaml). "
             "The config's guide: mapping gives its other settings.")] = None,
    decisions: Annotated[Optional[int], typer.Option(
        help="Record decisions instead of steps: every decisions.interval steps (10) the planner's candidates, up to "
             "this many (a learned selector's selector.candidates), its choice and the reward until the next one; for "
             "camera-frontier and map-frontier at one --alpha, or ppo-frontier. The warm start of a selector "
             "(train_frontier.yaml's warm_start.dataset).")] = None,
    dataset_id: Annotated[Optional[str], typer.Option(help="namespace/name-vN, its name-vN the folder's (default "
                                                           "autosearch/<folder name>).")] = None,
    description: Annotated[Optional[str], typer.Option(help="Human description stored in the metadata.")] = None,
    author: Annotated[Optional[list[str]], typer.Option(help="Author (repeatable), shown by 'minari list'.")] = None,
    beams: Beams = None,
    lidar_range: LidarRange = None,
    settings: Sets = None,
    plugins: Plugins = None,
    threads: Threads = None,
    force: Annotated[bool, typer.Option(help="Replace an existing dataset (once the new one is complete).")] = False,
    resume: Annotated[bool, typer.Option(
        help="Continue the interrupted collection at --out (same settings) from its committed episodes.")] = False,
) -> None:
    """Collect rollouts of a method into a dataset folder (Minari layout, HDF5).

    Every finished episode is on disk at once: a killed run keeps them, and the same
    command with --resume continues it.

    Example: autosearch collect --method camera-frontier --alpha-range 0.25 0.75 --worlds data/worlds/subt.h5 --episodes 4 --envs 16 --seed 0 --out datasets/autosearch/cfe-v0

    DAgger labels: autosearch collect --config data/configs/dagger_cfe.yaml --method ppo --checkpoint runs/ppo/checkpoints/bc.pt --expert camera-frontier --out datasets/autosearch/dagger-v0

    Guide values (train_guided.yaml's warm start): autosearch collect --config data/configs/bc_cfe.yaml --method guide-follower --guide camera-frontier --out datasets/follower-guided-train-v0

    Decisions (train_frontier.yaml's warm start): autosearch collect --config data/configs/bc_cfe.yaml --method camera-frontier --alpha 0.25 --decisions 32 --set decisions.driver=guide --set decisions.clearance=0.02 --out datasets/cfe-decisions-train-v0
    """
    from toolkit.dataset.collect import collect as run_collect
    from toolkit.dataset.config import build_collect_config
    from toolkit.rollout.config import parse_shard
    from toolkit.threads import set_threads

    sets = plugins_and_sets(plugins, settings)
    overrides, sim = rollout_overrides(worlds, world, split, episodes, envs, seed, alpha, alpha_range, checkpoint,
                                       max_steps, random_start, beams, lidar_range)
    overrides.update(shard=parse_shard(shard), dataset_id=dataset_id, description=description, author=author or None,
                     expert=expert, guide=guide, decisions=decisions)
    cfg = build_collect_config(method, config, overrides, sim, sets)
    set_threads(threads)
    with progress() as bar:  # inside the bar: an error is the one line printed
        task = bar.add_task(f"collecting {cfg.method}", total=len(cfg.episode_range), last="")
        result = run_collect(cfg, None, out_dir, force=force, resume=resume,
                             on_plan=lambda todo, committed: bar.update(task, completed=committed),
                             on_episode=lambda a: bar.update(task, advance=1,
                                                             last=f"{a['world']} {a['search_speed']:.2f} m²/s"))
    if result.resumed_from is not None:
        say(f"resumed {out_dir}: {result.resumed_from} episodes were committed, "
            f"{result.episodes - result.resumed_from} collected now")
    unit = "decision" if cfg.decisions.enabled else "transition"
    say(f"wrote {result.episodes} episodes ({result.total_steps:,} {unit}s) to {out_dir}: "
        f"{result.bytes / 1e6:.1f} MB, {result.bytes / max(result.total_steps, 1):.0f} B/{unit}")
    say(f"{result.seconds:.1f} s ({result.steps / max(result.seconds, 1e-9):,.0f} env-steps/s; writing "
        f"{result.write_seconds + result.finish_seconds:.1f} s)")


dataset_app = typer.Typer(help="Inspect, check, join and convert rollout datasets.", no_args_is_help=True)
app.add_typer(dataset_app, name="dataset")


@command(dataset_app, "info")
def dataset_info(
    path: Annotated[Path, typer.Argument(help="Dataset folder.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")] = False,
) -> None:
    """Episodes, steps, size, policy, worlds and search speed of a dataset.

    Example: autosearch dataset info datasets/autosearch/cfe-v0
    """
    from toolkit.dataset.info import dataset_info as info_of

    info = info_of(path)
    if as_json:
        print_json(info)
        return
    c = info["collection"]
    state = "complete" if c.get("complete") else f"incomplete ({info['episodes']} of {c.get('episodes_planned')} episodes)"
    say(f"{info['dataset_id']} ({info['format']}) at {info['path']}: {state}")
    say(info["description"])
    d = info["decisions"]
    unit = "transition" if d is None else "decision"
    deciding = ""
    if d is not None:
        driven = d.get("driver") + (f" at {d.get('clearance'):g} m clearance" if d.get("driver") == "guide" else "")
        deciding = (f"deciding among up to {d.get('candidates')} candidates every {d.get('interval')} steps, "
                    f"driven by the {driven}, ")
    say(f"{info['episodes']} episodes, {info['steps']:,} {unit}s, {info['size_mb']:.1f} MB "
        f"({info['bytes_per_transition']:.0f} B/{unit}); policy {info['policy']} {deciding}"
        f"{'' if info['expert'] is None else 'labelled by ' + info['expert'] + ', '}"
        f"{'' if info['guide'] is None else 'guided by ' + info['guide'] + ', '}"
        f"{'' if info['alpha_range'] is None else 'alpha ' + str(info['alpha_range']) + ', '}"
        f"seed {info['seed']}, shard {c.get('shard')}; sim {info['sim']}")
    table = Table(title="per world")
    for col in ("world", "episodes", "steps", "speed mean (m²/s)", "speed max", "coverage mean", "collisions"):
        table.add_column(col, justify="left" if col == "world" else "right")
    for w in info["worlds"]:
        table.add_row(literal(w["world"]), str(w["episodes"]), f"{w['steps']:,}", f"{w['speed_mean']:.2f}",
                      f"{w['speed_max']:.2f}", f"{w['coverage_mean']:.3f}", str(w["collisions"]))
    out.print(table)


@command(dataset_app, "validate")
def dataset_validate(
    path: Annotated[Path, typer.Argument(help="Dataset folder.")],
) -> None:
    """Check every rule of the format; list each problem on one line, exit 1 if any.

    Example: autosearch dataset validate datasets/autosearch/cfe-v0
    """
    from toolkit.dataset.validate import validate

    report = validate(path)
    for note in report.notes:
        say(f"note: {note}")
    for problem in report.problems:
        say(f"problem: {problem}")
    if report.problems:
        raise AutosearchError(f"{str(path)!r} is not a valid dataset: {len(report.problems)} problem(s) listed above")
    state = ""
    if report.complete is False:
        of = f" of {report.planned}" if report.planned is not None else ""
        state = (f", incomplete ({report.episodes}{of} episodes: the collection was interrupted; continue it with "
                 "'autosearch collect ... --resume')")
    say(f"{path}: valid{state}, {report.episodes} episodes, {report.steps:,} "
        f"{'decisions' if report.decisions else 'transitions'}")


@command(dataset_app, "merge")
def dataset_merge(
    sources: Annotated[list[Path], typer.Argument(help="Dataset folders (e.g. shards), or Minari ids under "
                                                       "MINARI_DATASETS_PATH.")],
    out_dir: Annotated[Path, typer.Option("--out", help="Dataset folder to create, named NAME-vN.")],
    dataset_id: Annotated[Optional[str], typer.Option(help="namespace/name-vN, its name-vN the folder's (default "
                                                           "autosearch/<folder name>).")] = None,
    description: Annotated[Optional[str], typer.Option(help="Human description (default: the sources').")] = None,
    force: Force = False,
) -> None:
    """Join datasets (shards of one run in the run's order) into one, by copy.

    Example: autosearch dataset merge shards/cfe-s0-v0 shards/cfe-s1-v0 --out datasets/autosearch/cfe-v0
    """
    from toolkit.dataset.merge import merge_datasets
    from toolkit.dataset.reader import RolloutReader
    from toolkit.dataset.writer import check_folder

    check_folder(out_dir, force, inputs=sources)
    for source in sources:  # refuse what is not a dataset before showing progress
        RolloutReader(source).close()
    with progress() as bar:
        task = bar.add_task("merging", total=None, last="")
        result = merge_datasets(sources, out_dir, dataset_id, description, force,
                                on_episode=lambda k: bar.update(task, advance=1, last=f"episode {k}"))
    how = "shards of one run, in episode order" if result.shards_of_one_run else "concatenated"
    say(f"merged {result.sources} datasets ({how}): {result.episodes} episodes, {result.steps:,} transitions "
        f"-> {out_dir}")


@command(dataset_app, "export")
def dataset_export(
    path: Annotated[Path, typer.Argument(help="Dataset folder.")],
    out_file: Annotated[Path, typer.Option("--out", help="File to write (.h5).")],
    fmt: Annotated[str, typer.Option("--format", help="Export format: d4rl.")] = "d4rl",
    obs_layout: Annotated[str, typer.Option(help="flat: observations (N, D) float32; dict: a group per key, as stored.")] = "flat",
    next_observations: Annotated[bool, typer.Option(help="Also write next_observations.")] = True,
    force: Force = False,
) -> None:
    """Export to D4RL's flat layout (observations, actions, rewards, terminals, timeouts, infos/*).

    Example: autosearch dataset export --format d4rl datasets/autosearch/cfe-v0 --out cfe_d4rl.h5
    """
    from toolkit.dataset.export import export_d4rl
    from toolkit.dataset.reader import RolloutReader
    from toolkit.rundir import check_output

    if fmt != "d4rl":
        raise AutosearchError(f"unknown export format {fmt!r}: use d4rl")
    RolloutReader(path).close()  # refuse what is not a dataset before showing progress
    check_output(out_file, force=force, folder=False, inputs=[path])
    with progress() as bar:
        task = bar.add_task("exporting", total=None, last="")
        result = export_d4rl(path, out_file, obs_layout, next_observations,
                             on_episode=lambda k: bar.update(task, advance=1, last=f"episode {k}"))
    say(f"wrote {result.rows:,} rows of {result.episodes} episodes to {out_file} ({result.bytes / 1e6:.1f} MB)")
