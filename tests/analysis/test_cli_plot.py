"""plot and report commands: bad input is one error line, exit 1, and no output."""

import json

from typer.testing import CliRunner

from cli import app
from tests.analysis.helpers import eval_run, three_episodes, train_run
from tests.test_cli_worlds import one_line_error


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def runs(tmp_path):
    cfe = eval_run(tmp_path / "cfe", "camera-frontier", three_episodes())
    mfe = eval_run(tmp_path / "mfe", "map-frontier", three_episodes())
    rnd = eval_run(tmp_path / "rnd", "random", [{"area": 10.0, "steps": 4, "collisions": 1}])
    train = train_run(tmp_path / "train", [{"world": "w", "area": 100.0}] * 5)
    return cfe, mfe, rnd, train


def test_bad_inputs_one_line_and_no_output(tmp_path):
    cfe, mfe, rnd, train = runs(tmp_path)
    out = tmp_path / "o.png"
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "manifest.json").write_text(json.dumps({"format": "something.else"}))
    (tmp_path / "plain").mkdir()
    one_line_error(run("plot", "fig7", tmp_path / "missing", "--out", out), "not found")
    one_line_error(run("plot", "fig7", tmp_path / "foreign", "--out", out), "is not an autosearch run folder")
    one_line_error(run("plot", "fig7", tmp_path / "plain", "--out", out), "has no manifest.json")
    one_line_error(run("plot", "fig7", cfe, rnd, "--out", out), "is a run of method 'random': plot fig7 takes runs of "
                                                                "camera-frontier and map-frontier")
    one_line_error(run("plot", "compare", cfe, train, "--out", out), "is a training run ('autosearch train'): "
                                                                     "plot compare takes an evaluation run")
    one_line_error(run("plot", "fig8", cfe, "--out", out), "is an evaluation run ('autosearch eval'): plot fig8 takes "
                                                           "a training run")
    one_line_error(run("plot", "fig8", train, "--reference", train, "--out", out), "plot fig8 --reference takes an evaluation run")
    elsewhere = eval_run(tmp_path / "z", "camera-frontier", [{"world": "z", "area": 1.0}])
    one_line_error(run("plot", "fig8", train, "--reference", elsewhere, "--out", out), "none of the training worlds")
    one_line_error(run("plot", "sensitivity", cfe, train, "--out", out), "is a training run")
    one_line_error(run("plot", "fig7", cfe, "--out", tmp_path / "o.svg"), "must name a .png file")
    (tmp_path / "afile").write_text("x")
    one_line_error(run("plot", "fig7", cfe, "--out", tmp_path / "afile" / "o.png"), "is a file, not a folder")
    one_line_error(run("plot", "fig7", cfe, "--out", cfe / "o.png"), "lies inside the input")
    one_line_error(run("plot", "fig7", cfe, "--metric", "area", "--out", out), "--metric 'area'")
    one_line_error(run("report", cfe, "--out", tmp_path / "r.txt"), "must name a .md file")
    one_line_error(run("report", cfe, tmp_path / "foreign", "--out", tmp_path / "r.md"), "not an autosearch run")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "cfe", "foreign", "mfe", "plain", "rnd", "train", "z"]


def test_existing_output_needs_force(tmp_path):
    cfe, mfe, rnd, train = runs(tmp_path)
    out = tmp_path / "f.png"
    r = run("plot", "fig7", cfe, mfe, "--out", out)
    assert r.exit_code == 0, r.output
    assert "CFE: 3 episodes, mean 7.83, max 20.00 m²/s (speed)" in r.stdout
    before = out.read_bytes()
    one_line_error(run("plot", "fig7", cfe, "--out", out), "already exists")
    assert out.read_bytes() == before
    # the PDF alone in the way is refused too, before any work
    out.unlink()
    one_line_error(run("plot", "fig7", cfe, "--out", out), "f.pdf")
    assert not out.exists()
    r = run("plot", "fig7", cfe, "--out", out, "--force")
    assert r.exit_code == 0 and out.exists()


def test_commands_print_results(tmp_path):
    cfe, mfe, rnd, train = runs(tmp_path)
    r = run("plot", "compare", cfe, mfe, rnd, "--out", tmp_path / "c.png")
    assert r.exit_code == 0, r.output
    # rates: CFE (100 + 20 + 75) / 3 / 50 s = 1.30; random 10 m^2 / 50 s = 0.20
    assert "w: CFE 1.30, MFE 1.30, random 0.20 m²/s (mean search rate)" in r.stdout
    r = run("plot", "fig8", train, "--window", "3", "--reference", cfe, "--out", tmp_path / "f8.png")
    assert r.exit_code == 0, r.output
    assert f"{train}: 5 episodes, last rolling mean 2.00 m²/s (speed)" in r.stdout


def test_real_eval_runs_end_to_end(tmp_path):
    """Run folders written by 'autosearch eval' itself (a tiny world, 30 steps) go
    through fig7, compare and report: the analysis reads the runner's real format."""
    from tests.evaluate.test_eval import two_rooms
    from toolkit.worldgen.bank import WorldBank

    bank = tmp_path / "b.h5"
    WorldBank([two_rooms()]).save(bank)
    for method, alpha in (("camera-frontier", ("0.25", "0.75")), ("map-frontier", ("0", "1"))):
        r = run("eval", "--method", method, "--alpha-range", *alpha, "--worlds", bank, "--episodes", "3", "--envs", "3",
                "--max-steps", "30", "--random-start", "--threads", "1", "--out", tmp_path / method)
        assert r.exit_code == 0, r.output
    cfe, mfe = tmp_path / "camera-frontier", tmp_path / "map-frontier"
    r = run("plot", "fig7", cfe, mfe, "--out", tmp_path / "f7.png")
    assert r.exit_code == 0 and "CFE: 3 episodes" in r.stdout, r.output
    r = run("plot", "compare", cfe, mfe, "--out", tmp_path / "c.png")
    assert r.exit_code == 0 and "rooms: CFE" in r.stdout, r.output
    r = run("report", cfe, mfe, "--out", tmp_path / "R.md")
    assert r.exit_code == 0, r.output
    text = (tmp_path / "R.md").read_text()
    assert "| rooms |" in text and "](R_fig7.png)" in text and "](R_compare0.png)" in text


def test_mixed_world_sets_are_said_and_views_chosen(tmp_path):
    # CFE on procedural-like worlds beside MFE on SubT-like ones: said, in every output
    cfe = eval_run(tmp_path / "cfe", "camera-frontier", [{"world": "tunnel100", "area": 100.0}])
    mfe = eval_run(tmp_path / "mfe", "map-frontier", [{"world": "urban_circuit_01", "area": 50.0}],
                   sim={"max_steps": 200})
    said = (f"note: the runs ran on different worlds ({cfe} on tunnel100; {mfe} on urban_circuit_01): compare them "
            "only where they share worlds")
    budgets = f"note: the runs have different episode budgets (50 s: {cfe}; 100 s: {mfe}): their areas"
    for cmd in ("fig7", "compare"):
        r = run("plot", cmd, cfe, mfe, "--out", tmp_path / f"{cmd}.png")
        assert r.exit_code == 0, r.output
        assert said in r.stdout and budgets in r.stdout, r.stdout
        assert json.loads((tmp_path / f"{cmd}.json").read_text())["notes"][0] == said[len("note: "):]
    # rates: CFE 100 m^2 / 50 s = 2; MFE 50 m^2 / 100 s = 0.5; one panel per world (two worlds)
    r = run("plot", "compare", cfe, mfe, "--out", tmp_path / "c2.png")
    assert "tunnel100: CFE (100 steps) 2.00 m²/s" in r.stdout and "urban_circuit_01: MFE (200 steps) 0.50" in r.stdout
    one_line_error(run("plot", "compare", cfe, mfe, "--view", "pooled", "--out", tmp_path / "c3.png"),
                   "pooling them over all worlds would set one method's worlds beside another's")
    one_line_error(run("plot", "compare", cfe, "--view", "kinds", "--out", tmp_path / "c3.png"), "--view 'kinds'")
    assert not list(tmp_path.glob("c3.*"))
    r = run("plot", "compare", cfe, "--view", "pooled", "--out", tmp_path / "c4.png")
    assert r.exit_code == 0 and "all worlds (1 world): CFE 2.00 m²/s" in r.stdout, r.output
