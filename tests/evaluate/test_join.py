"""Shards of an evaluation (one per machine) join into the run one machine writes:
episodes.csv byte for byte, the same curves; anything else is refused in one line."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from cli import app
from tests.evaluate.test_eval import corridor, two_rooms
from tests.test_cli_worlds import one_line_error
from toolkit.rundir import read_run
from toolkit.worldgen.bank import WorldBank

runner = CliRunner()


@pytest.fixture()
def bank(tmp_path):
    path = tmp_path / "two.h5"
    WorldBank([two_rooms(), corridor()]).save(path)
    return path


def evaluate(bank, out, *extra):
    # 3 episodes per world, frontier alpha drawn per episode and random starts: every
    # episode depends on its own streams
    r = runner.invoke(app, ["eval", "--method", "camera-frontier", "--alpha-range", "0.25", "0.75", "--worlds",
                            str(bank), "--episodes", "3", "--max-steps", "25", "--random-start", "--seed", "4",
                            "--envs", "2", "--threads", "1", "--out", str(out), *extra])
    assert r.exit_code == 0, r.output
    return out


def test_three_shards_join_into_the_unsharded_run(bank, tmp_path):
    whole = evaluate(bank, tmp_path / "whole")
    shards = [evaluate(bank, tmp_path / f"s{i}", "--shard", f"{i}/3") for i in (2, 0, 1)]  # any order
    assert [len(read_run(s)) for s in sorted(shards)] == [2, 2, 2]  # 6 episodes in blocks of 2
    r = runner.invoke(app, ["eval-join", *map(str, shards), "--out", str(tmp_path / "joined")])
    assert r.exit_code == 0 and "joined 3 shards: 6 episodes" in r.stdout, r.output
    joined = tmp_path / "joined"
    assert (joined / "episodes.csv").read_bytes() == (whole / "episodes.csv").read_bytes()
    a, b = read_run(joined), read_run(whole)
    assert a.curves.keys() == b.curves.keys() and a.dt == b.dt
    for name in a.curves:
        assert np.array_equal(a.curves[name], b.curves[name], equal_nan=True), name
    m, w = json.loads((joined / "manifest.json").read_text()), json.loads((whole / "manifest.json").read_text())
    assert m["config"] == w["config"] and m["episodes"] == 6
    assert [j["shard"] for j in m["joined_from"]] == [[0, 3], [1, 3], [2, 3]]
    assert m["env_steps"] == sum(json.loads((s / "manifest.json").read_text())["env_steps"] for s in shards)


def test_what_is_not_every_shard_of_one_run_is_refused(bank, tmp_path):
    s0, s1 = evaluate(bank, tmp_path / "s0", "--shard", "0/2"), evaluate(bank, tmp_path / "s1", "--shard", "1/2")
    other = evaluate(bank, tmp_path / "o1", "--shard", "1/2", "--max-steps", "20")
    out = tmp_path / "j"
    one_line_error(runner.invoke(app, ["eval-join", str(s0), "--out", str(out)]), "shard(s) 1/2 missing")
    one_line_error(runner.invoke(app, ["eval-join", str(s0), str(s1), str(s1), "--out", str(out)]), "given twice")
    one_line_error(runner.invoke(app, ["eval-join", str(s0), str(other), "--out", str(out)]),
                   "shards of different runs (their settings differ: sim)")
    three = evaluate(bank, tmp_path / "t2", "--shard", "2/3")
    one_line_error(runner.invoke(app, ["eval-join", str(s0), str(s1), str(three), "--out", str(out)]),
                   "different numbers of shards")
    one_line_error(runner.invoke(app, ["eval-join", str(s0), str(s1), "--out", str(s0 / "inside")]),
                   "lies inside the input")
    one_line_error(runner.invoke(app, ["eval", "--worlds", str(bank), "--episodes", "1", "--shard", "2/2", "--out",
                                       str(out)]), "give I/M with 0 <= I < M")
    one_line_error(runner.invoke(app, ["eval", "--worlds", str(bank), "--episodes", "1", "--shard", "0/3", "--out",
                                       str(out)]), "more shards than the run's 2 episodes")
    assert not out.exists()
