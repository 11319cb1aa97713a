"""World commands: gen-worlds, import-world, worlds, default-worlds."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.table import Table

from toolkit.cli.app import command, literal, out, progress, say
from toolkit.cli.options import Force

# The shared folder sits beside the repository (../shared from the repo root).
DEFAULT_SUBT_DIR = Path(__file__).resolve().parents[3] / "shared" / "subt"


def _write_previews(worlds, folder: Path) -> None:
    from toolkit.worldgen.preview import write_previews

    paths = write_previews(worlds, folder)
    say(f"wrote {len(paths)} previews to {folder}")


@command()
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
    force: Force = False,
) -> None:
    """Generate procedural tunnel/urban worlds into a world bank.

    Example: autosearch gen-worlds --kind tunnel --count 16 --seed 7 --difficulty 0..1 --size 300 --out tunnels.h5
    """
    from toolkit.rundir import check_creatable, check_output
    from toolkit.worldgen.bank import WorldBank
    from toolkit.worldgen.generate import check_args, generate_worlds, parse_range

    check_output(out_file, force=force, folder=False, what="world bank")
    lo_hi = parse_range(difficulty)
    check_args(kind, count, seed, size, resolution, split)
    if preview is not None:
        check_creatable(preview, "--preview")
    with progress() as bar:
        task = bar.add_task(f"generating {kind} worlds", total=count, last="")
        worlds = generate_worlds(
            kind, count, seed, lo_hi, size, resolution, split=split,
            on_world=lambda w: bar.update(task, advance=1, last=w.name),
        )
        WorldBank(worlds).save(out_file)  # inside the bar: a write error is the one line printed
    say(f"wrote {len(worlds)} worlds to {out_file}")
    if preview is not None:
        _write_previews(worlds, preview)


@command()
def import_world(
    path: Annotated[Path, typer.Argument(help="A ROS map .yaml, a plain .png/.pgm, or a SubT .sdf.")],
    out_file: Annotated[Path, typer.Option("--out", help="World bank to write (.h5).")],
    resolution: Annotated[
        Optional[float],
        typer.Option(help="Target m per cell: a .yaml map keeps its own unless given, a .sdf defaults to 0.5; "
                          "m per pixel for a plain image (required)."),
    ] = None,
    name: Annotated[Optional[str], typer.Option(help="World name (default: the file stem).")] = None,
    start: Annotated[Optional[str], typer.Option(help="Preferred start X,Y[,YAW] for maps and images.")] = None,
    catalog: Annotated[Optional[Path], typer.Option(help="SubT tile catalog (default: beside the worlds folder).")] = None,
    append: Annotated[bool, typer.Option(help="Add to an existing bank instead of creating one.")] = False,
    force: Force = False,
    preview: Annotated[Optional[Path], typer.Option(help="Folder for a PNG preview.")] = None,
) -> None:
    """Import a map, image or SubT tile world into a world bank.

    Example: autosearch import-world ../shared/subt/worlds/urban_circuit_practice_03.sdf --out subt.h5 --append
    """
    from toolkit.rundir import check_creatable, check_output
    from toolkit.worldgen.bank import WorldBank
    from toolkit.worldgen.importers import import_world as load_world
    from toolkit.worldgen.importers import parse_pose, source_files
    from toolkit.worldgen.world import reachable_warning

    check_output(out_file, force=force, folder=False, append=append, inputs=source_files(path, catalog),
                 what="world bank", hint=" (or --append to add to it)")
    if preview is not None:
        check_creatable(preview, "--preview")
    world = load_world(path, resolution, name, parse_pose(start), catalog)
    # everything to print is worked out before the bank is written: a command that
    # wrote its output never fails afterwards
    w, h = world.size_m
    lines = [f"{world.name}: {w:.1f} x {h:.1f} m at {world.resolution:g} m, free {world.free_area_m2:,.1f} m², "
             f"reachable {world.reachable_area_m2:,.1f} m²"]
    warning = reachable_warning(world)
    if warning:
        lines.append(warning)
    if world.provenance.get("importer") == "subt":
        dot = world.provenance.get("dot_check")
        check = (f".dot edges joined {dot.get('edges_joined')}/{dot.get('edges')}" if isinstance(dot, dict)
                 else f"no {path.with_suffix('.dot').name} beside it: the .dot graph check was skipped (noted in provenance)")
        lines.append(f"tiles {world.provenance.get('tiles')}, {check}")
    if append:
        bank = WorldBank.append_to(out_file, [world])
        say(f"added {world.name!r} to {out_file} ({len(bank)} worlds)")
    else:
        WorldBank([world]).save(out_file)
        say(f"wrote {world.name!r} to {out_file}")
    for line in lines:
        say(line)
    if preview is not None:
        _write_previews([world], preview)


def _source(entry: dict) -> str:
    prov = entry.get("provenance", {})
    if "generator" in prov:
        return f"{prov['generator']} seed {prov.get('seed')}"
    return str(prov.get("source", "?"))


@command()
def worlds(
    bank_file: Annotated[Path, typer.Argument(help="World bank (.h5).")],
    preview: Annotated[Optional[Path], typer.Option(help="Folder for PNG previews of every world.")] = None,
) -> None:
    """List the worlds of a bank (reads no grid unless --preview).

    Example: autosearch worlds data/worlds/subt.h5 --preview previews/
    """
    from toolkit.rundir import check_creatable
    from toolkit.worldgen.bank import WorldBank

    if preview is not None:
        check_creatable(preview, "--preview")
    index = WorldBank.index(bank_file)
    table = Table(title=literal(f"{bank_file} ({len(index)} worlds)"))
    numbers = ("free (m²)", "reachable (m²)", "artifacts", "difficulty")
    for col in ("name", "kind", "split", "size (m)", "free (m²)", "reachable (m²)", "artifacts", "difficulty", "source"):
        table.add_column(col, justify="right" if col in numbers else "left")

    def area(e: dict, key: str) -> str:
        return f"{e[key]:,.0f}" if isinstance(e.get(key), (int, float)) else "?"

    for e in index:
        rows, cols = e["shape"]
        res = e["resolution"]
        table.add_row(*map(literal, (
            e["name"], e["kind"], e.get("split", ""), f"{cols * res:.1f} x {rows * res:.1f}",
            area(e, "free_area_m2"), area(e, "reachable_area_m2"), str(len(e.get("artifacts", ()))),
            f"{e['difficulty']:.2f}", _source(e),
        )))
    out.print(table)
    if preview is not None:
        _write_previews(list(WorldBank.load(bank_file)), preview)


@command()
def default_worlds(
    out_dir: Annotated[Path, typer.Option("--out", help="Folder for subt.h5 and procedural.h5.")] = Path("data/worlds"),
    subt_dir: Annotated[Path, typer.Option(help="Folder with the SubT worlds/ and tile_catalog.json.")] = DEFAULT_SUBT_DIR,
    preview: Annotated[Optional[Path], typer.Option(help="Folder for PNG previews.")] = None,
    force: Annotated[bool, typer.Option(help="Replace existing banks in --out.")] = False,
) -> None:
    """Build the default world banks (SubT courses and the procedural train/test bank).

    Example: autosearch default-worlds --out outputs/worlds --preview outputs/previews
    """
    from toolkit.rundir import check_creatable, check_output
    from toolkit.worldgen.defaults import BANK_FILES, build_default_worlds, default_world_count

    if not out_dir.is_dir():
        check_output(out_dir, folder=True, option="--out")  # its parent must exist and be writable
        out_dir.mkdir()
    for file in BANK_FILES:
        check_output(out_dir / file, force=force, folder=False, inputs=[subt_dir], what="world bank")
    if preview is not None:
        check_creatable(preview, "--preview")
    with progress() as bar:
        task = bar.add_task("building default worlds", total=default_world_count(), last="")
        banks = build_default_worlds(out_dir, subt_dir, on_world=lambda w: bar.update(task, advance=1, last=w.name))
    for file, bank in banks.items():
        say(f"wrote {len(bank)} worlds to {out_dir / file}")
        if preview is not None:
            _write_previews(list(bank), preview / Path(file).stem)
