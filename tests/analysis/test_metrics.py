"""Every metric against hand-computed values on hand-made run folders."""

import math

import numpy as np
import pytest

from tests.analysis.helpers import eval_run, three_episodes, train_run
from toolkit.analysis.metrics import (Summary, bound_m2, bound_speed, budget_s, episode_metrics, eval_summary,
                                      search_rate, search_speed)
from toolkit.analysis.runs import load_run
from toolkit.analysis.tables import groups, summary_rows


def test_definitions_by_hand():
    assert budget_s({"max_steps": 1000, "dt": 0.5}) == 500.0
    # pi 5^2 + 2 * 5 * 0.6 * 500 = 78.54 + 3000 = 3078.54 m^2, over 500 s: 6.157 m^2/s (the paper's setup)
    assert bound_m2(5.0, 0.6, 500.0) == pytest.approx(25 * math.pi + 3000)
    assert bound_speed(5.0, 0.6, 500.0) == pytest.approx(6.1571, abs=1e-4)
    # a robot that sees 20 m^2 and crashes after 1 s: A/T = 20 m^2/s, but over a 500 s budget 0.04
    assert search_speed(20.0, 1.0) == 20.0 and search_rate(20.0, 500.0) == 0.04


def test_three_episodes_of_a_run(tmp_path):
    run = load_run(eval_run(tmp_path / "cfe", "camera-frontier", three_episodes()), "eval", "test")
    m = episode_metrics(run.run.columns, run.sim)
    # T_budget = 100 steps x 0.5 s = 50 s; durations 50, 1, 50 s
    np.testing.assert_allclose(m.duration, [50.0, 1.0, 50.0])
    np.testing.assert_allclose(m.speed, [2.0, 20.0, 1.5])  # A/T
    np.testing.assert_allclose(m.rate, [2.0, 0.4, 1.5])  # A/T_budget: the crash keeps its 20 m^2 over 50 s
    assert m.collided.tolist() == [False, True, False]
    # bound(50 s) = 78.5398 + 300 = 378.5398 m^2; bound(1 s) = 78.5398 + 6 = 84.5398 m^2
    np.testing.assert_allclose(m.rate_bound, [100 / 378.5398, 20 / 378.5398, 75 / 378.5398], rtol=1e-6)
    np.testing.assert_allclose(m.speed_bound, [100 / 378.5398, 20 / 84.5398, 75 / 378.5398], rtol=1e-6)

    (row,) = summary_rows(groups([run]))
    speed, rate = row["speed"], row["rate"]
    assert speed.n == 3 and speed.mean == pytest.approx(23.5 / 3) and speed.max == 20.0
    # deviations from 7.8333: -5.8333, 12.1667, -6.3333; squares sum 222.1667; / 2 -> 111.0833
    assert speed.std == pytest.approx(math.sqrt(111.08333), rel=1e-5)
    assert rate.mean == pytest.approx(1.3) and rate.max == 2.0
    assert rate.std == pytest.approx(math.sqrt(0.67))  # (0.49 + 0.81 + 0.04) / 2
    assert rate.lo <= rate.mean <= rate.hi and 0.4 <= rate.lo and rate.hi <= 2.0
    assert row["collided"] == 1 and row["coverage"] == pytest.approx(195 / 3000)
    assert row["rate_bound"] == pytest.approx(1.3 * 50 / 378.5398, rel=1e-6)
    assert row["bound_speed_budget"] == pytest.approx(378.5398 / 50, rel=1e-6)
    assert row["oracle"] is None


def test_fraction_of_oracle(tmp_path):
    eps = [{"area": 100.0, "start": (1, 1, 0)}, {"area": 50.0, "start": (2, 2, 0)}]
    cfe = eval_run(tmp_path / "cfe", "camera-frontier", eps)
    # the oracle ran the same episodes (same starts) with a different LiDAR, which it does not use
    oracle = eval_run(tmp_path / "or", "oracle-camera-frontier", [{**e, "area": 2 * e["area"]} for e in eps],
                      sim={"lidar_range": 5.0})
    rows = summary_rows(groups([load_run(cfe, "eval", "t"), load_run(oracle, "eval", "t")]))
    o = rows[0]["oracle"]
    # mean rate 75 / 50 = 1.5 m^2/s against 150 / 50 = 3: exactly half in every paired resample
    assert o["ratio"] == 0.5 and o["paired"] and o["lo"] == pytest.approx(0.5) and o["hi"] == pytest.approx(0.5)
    assert rows[0]["setting"] == "LiDAR 100 m" and rows[1]["oracle"] is None
    # an oracle of another budget is not the same world and setting
    other = eval_run(tmp_path / "or2", "oracle-camera-frontier", eps, sim={"max_steps": 200})
    rows = summary_rows(groups([load_run(cfe, "eval", "t"), load_run(other, "eval", "t")]))
    assert rows[0]["oracle"] is None


def test_training_run_metrics(tmp_path):
    run = load_run(train_run(tmp_path / "t", [{"area": 100.0}, {"area": 20.0, "steps": 2, "collision": True}]),
                   "train", "t")
    m = episode_metrics(run.run.columns, run.sim, "train")
    # duration = steps x dt: 50 s and 1 s; the same definitions as for evaluations
    np.testing.assert_allclose(m.speed, [2.0, 20.0])
    np.testing.assert_allclose(m.rate, [2.0, 0.4])
    np.testing.assert_allclose(m.speed, run.run.columns["search_speed"])
    np.testing.assert_allclose(m.rate, run.run.columns["search_rate"])
    assert m.collided.tolist() == [False, True]


def test_summary_of_one_and_none():
    s = Summary.of([3.0])
    assert (s.n, s.mean, s.max, s.lo, s.hi) == (1, 3.0, 3.0, 3.0, 3.0) and math.isnan(s.std)
    assert Summary.of([]).n == 0 and math.isnan(Summary.of([]).mean)


def eval_rows():
    # world b (tunnel): 10 m^2 in 10 s, 40 m^2 in 20 s; world a (urban): 3 m^2 in 1 s, 7 m^2 in 7 s;
    # world c (urban): 50 m^2 in 25 s, 30 m^2 in 30 s
    def row(world, area, t, **kw):
        return {"world": world, "searched_m2": area, "time_s": t, "coverage": area / 100, "collisions": 0,
                "exhausted": False, "artifacts_found": 0, "artifacts_total": 0, **kw}

    return [row("b", 10.0, 10.0, artifacts_found=3, artifacts_total=20, end_reason="time"),
            row("a", 3.0, 1.0, collisions=1, end_reason="collision"),
            row("b", 40.0, 20.0, collisions=1, exhausted=True, artifacts_found=6, artifacts_total=20,
                end_reason="collision"),
            row("a", 7.0, 7.0, end_reason="time"), row("c", 50.0, 25.0, end_reason="time"),
            row("c", 30.0, 30.0, end_reason="map complete")]


def test_eval_summary_per_world_then_pooled():
    rows = eval_rows()
    s = eval_summary(rows, {"a": "urban", "b": "tunnel", "c": "urban"})
    assert [(r["name"], r["pooled"], r["worlds"], r["episodes"]) for r in s] == [
        ("b", False, 1, 2), ("a", False, 1, 2), ("c", False, 1, 2),
        ("tunnel", True, 1, 2), ("urban", True, 2, 4), ("all worlds", True, 3, 6)]
    b, a, c, tunnel, urban, every = s
    # A/T: b 1 and 2; a 3 and 1; c 2 and 1
    assert b["speed_mean"] == 1.5 and b["speed_max"] == 2.0 and b["searched_mean"] == 25.0
    assert b["collisions"] == 1 and b["exhausted"] == 1 and b["artifacts_mean"] == 4.5 and b["artifacts_total"] == 20
    assert a["searched_mean"] == 5.0 and a["speed_mean"] == 2.0 and a["speed_max"] == 3.0
    # urban pools a and c: areas 3, 7, 50, 30 -> 22.5 m^2; speeds 3, 1, 2, 1 -> 1.75
    assert urban["searched_mean"] == 22.5 and urban["speed_mean"] == 1.75 and urban["speed_max"] == 3.0
    assert urban["collisions"] == 1 and urban["coverage_mean"] == pytest.approx(0.225)
    assert tunnel["searched_mean"] == b["searched_mean"]
    # all six: (10 + 40 + 3 + 7 + 50 + 30) / 6 = 23.33 m^2; speeds (1 + 2 + 3 + 1 + 2 + 1) / 6 = 1.667
    assert every["searched_mean"] == pytest.approx(140 / 6) and every["speed_mean"] == pytest.approx(10 / 6)
    assert every["collisions"] == 2 and every["exhausted"] == 1
    # artifacts: found 3, 0, 6, 0, 0, 0 of totals 20, 0, 20, 0, 0, 0 per episode
    assert every["artifacts_mean"] == 1.5 and every["artifacts_total"] == pytest.approx(40 / 6)


def test_eval_summary_without_kinds_and_of_one_world():
    rows = eval_rows()
    # no kinds (a bank that is gone) or a single kind: all worlds is the only pooled row
    for kinds in (None, {"a": "urban", "b": "urban", "c": "urban"}, {"a": "urban", "b": "tunnel"}):
        names = [r["name"] for r in eval_summary(rows, kinds) if r["pooled"]]
        assert names == ["all worlds"], kinds
    one = [r for r in rows if r["world"] == "a"]
    (a,) = eval_summary(one)  # a single world: its row is the pooled one
    assert a["name"] == "a" and not a["pooled"]
    old = [{k: v for k, v in r.items() if not k.startswith("artifacts")} for r in one]
    (a,) = eval_summary(old)  # rows from before artifacts
    assert math.isnan(a["artifacts_mean"]) and a["artifacts_total"] == 0


def test_print_summary_ends_with_pooled_rows(monkeypatch):
    from rich.console import Console

    import toolkit.cli.evaluate as cli_eval

    console = Console(record=True, width=200)
    monkeypatch.setattr(cli_eval, "out", console)
    cli_eval.print_summary(eval_rows(), "cfe -> runs/x", {"a": "urban", "b": "tunnel", "c": "urban"})
    lines = [" ".join(line.replace("│", " ").replace("┃", " ").split()) for line in console.export_text().splitlines()]
    assert "world episodes searched mean (m²) speed mean A/T (m²/s) speed max coverage mean collisions exhausted " \
           "artifacts mean ended by" in lines
    assert "b 2 25 1.50 2.00 0.250 1 1 4.5 of 20 time 1, collision 1" in lines
    # a rule under the worlds, then the pooled rows
    below = lines.index("c 2 40 1.50 2.00 0.400 0 0 0.0 of 0 time 1, map complete 1") + 1
    assert lines[below].startswith("├")
    assert lines[below + 1] == "tunnel (1 world) 2 25 1.50 2.00 0.250 1 1 4.5 of 20 time 1, collision 1"
    # 22.5 m^2 to even: 22
    assert "urban (2 worlds) 4 22 1.75 3.00 0.225 1 0 0.0 of 0 time 2, map complete 1, collision 1" in lines
    assert lines[-2] == "all 3 worlds 6 23 1.67 3.00 0.233 2 1 1.5 of 6.7 time 3, map complete 1, collision 2"


def test_setting_labels_name_what_differs():
    from toolkit.analysis.tables import label_keys, setting_label

    a = {"lidar_range": 100.0, "random_start": False, "crop_size": 32, "max_steps": 1000}
    b = {"lidar_range": 30.0, "random_start": True, "crop_size": 16, "max_steps": 1000}
    assert label_keys([a, b]) == ["lidar_range", "random_start"]  # crops left out beside real differences
    assert setting_label(b, label_keys([a, b])) == "LiDAR 30 m, random start"
    assert label_keys([a, {**a, "crop_size": 16}]) == ["crop_size"]  # but named when they are all that differs
    assert label_keys([a, a]) == []


def test_eval_prints_pooled_rows_per_kind_of_its_bank(tmp_path):
    """'autosearch eval' passes its bank's world kinds: two worlds of two kinds give a
    row per kind and one over both, with the mean searched area."""
    from typer.testing import CliRunner

    from cli import app
    from tests.evaluate.test_eval import corridor, two_rooms
    from toolkit.worldgen.bank import WorldBank

    rooms, hall = two_rooms(), corridor()
    rooms.kind, hall.kind = "urban", "tunnel"
    WorldBank([rooms, hall]).save(tmp_path / "b.h5")
    r = CliRunner().invoke(app, ["eval", "--method", "camera-frontier", "--worlds", str(tmp_path / "b.h5"),
                                 "--episodes", "2", "--envs", "2", "--max-steps", "8", "--threads", "1",
                                 "--out", str(tmp_path / "run")])
    assert r.exit_code == 0, r.output
    rows = load_run(tmp_path / "run", "eval", "test").run.rows()
    lines = [" ".join(line.replace("│", " ").split()) for line in r.stdout.splitlines()]
    mean = {w: np.mean([x["searched_m2"] for x in rows if x["world"] == w]) for w in ("rooms", "corridor")}
    assert any(line.startswith(f"urban (1 world) 2 {mean['rooms']:.0f} ") for line in lines), r.stdout
    assert any(line.startswith(f"tunnel (1 world) 2 {mean['corridor']:.0f} ") for line in lines), r.stdout
    every = np.mean([x["searched_m2"] for x in rows])
    assert any(line.startswith(f"all 2 worlds 4 {every:.0f} ") for line in lines), r.stdout


def test_alpha_settings_are_groups_of_their_own(tmp_path):
    # CFE at a fixed alpha 0.5 and CFE drawing alpha from U(0.25, 0.75), one simulator
    # setting: two groups (they were pooled into one), named by their alpha
    fixed = eval_run(tmp_path / "fixed", "camera-frontier", [{"area": 100.0}, {"area": 60.0}],
                     config={"alpha_range": [0.5, 0.5]})
    drawn = eval_run(tmp_path / "drawn", "camera-frontier", [{"area": 40.0, "alpha": 0.3}, {"area": 20.0, "alpha": 0.7}],
                     config={"alpha_range": [0.25, 0.75]})
    rnd = eval_run(tmp_path / "rnd", "random", [{"area": 10.0, "alpha": float("nan")}])
    runs = [load_run(p, "eval", "t") for p in (fixed, drawn, rnd)]
    assert [r.alpha for r in runs] == [(0.5, 0.5), (0.25, 0.75), None]
    rows = summary_rows(groups(runs))
    assert [(r["name"], r["episodes"]) for r in rows] == [("CFE (α 0.5)", 2), ("CFE (α U(0.25, 0.75))", 2),
                                                          ("random", 1)]
    assert rows[0]["rate"].mean == pytest.approx(1.6) and rows[1]["rate"].mean == pytest.approx(0.6)
    # one fixed-alpha run alone: its legend name is the method's, its setting says the alpha
    from toolkit.analysis.tables import describe_setting

    assert summary_rows(groups(runs[:1]))[0]["name"] == "CFE"
    assert describe_setting(runs[0].sim, runs[0].alpha, []) == "α 0.5"
    assert describe_setting(runs[0].sim, runs[0].alpha, ["max_steps"]) == "100 steps, α 0.5"
    assert describe_setting(runs[2].sim, runs[2].alpha, []) == ""
    # a method the registry does not know has an alpha where its episodes recorded one
    plugin = load_run(eval_run(tmp_path / "plugin", "my-planner", [{"area": 5.0, "alpha": 0.2}]), "eval", "t")
    assert plugin.alpha == (0.2, 0.2)
