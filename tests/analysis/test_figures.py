"""Fig. 7, Fig. 8, compare and sensitivity on hand-made run folders: the numbers they
draw, the files they write."""

import json

import numpy as np
import pytest

from tests.analysis.helpers import eval_run, train_run
from toolkit.analysis.compare import hold_last, plot_compare
from toolkit.analysis.fig7 import plot_fig7
from toolkit.analysis.fig8 import ALL, plot_fig8, rolling_max, rolling_mean
from toolkit.analysis.sensitivity import plot_sensitivity
from toolkit.errors import AutosearchError
from toolkit.provenance import file_sha256


def slow_rolling(x, w, f):
    return np.array([f(x[max(0, i - w + 1): i + 1]) for i in range(len(x))])


@pytest.mark.parametrize("w", [1, 2, 3, 4, 7, 50])
def test_rolling_against_slow_reference(w):
    x = np.random.default_rng(3).normal(size=40)
    np.testing.assert_allclose(rolling_mean(x, w), slow_rolling(x, w, np.mean))
    np.testing.assert_array_equal(rolling_max(x, w), slow_rolling(x, w, np.max))


def test_fig7_bins_and_sidecar(tmp_path):
    # CFE: alphas 0.3 and 0.35 share bin [0.3, 0.4): A/T 2 and 4 -> mean 3; MFE one episode in [0.9, 1.0]
    cfe = eval_run(tmp_path / "cfe", "camera-frontier", [{"area": 100.0, "alpha": 0.3}, {"area": 200.0, "alpha": 0.35},
                                                         {"area": 50.0, "alpha": 0.6}])
    mfe = eval_run(tmp_path / "mfe", "map-frontier", [{"area": 60.0, "alpha": 0.95}])
    out = tmp_path / "f" / "fig7.png"
    out.parent.mkdir()
    data = plot_fig7([cfe, mfe], out)
    d = data["methods"]["camera-frontier"]
    assert d["n"][3] == 2 and d["mean"][3] == 3.0 and d["n"][6] == 1 and d["mean"][6] == 1.0
    assert np.isnan(d["lo"][6])  # one episode: no interval
    assert d["overall_mean"] == pytest.approx(350 / 150) and data["methods"]["map-frontier"]["mean"][9] == pytest.approx(1.2)
    assert out.stat().st_size > 10_000 and out.with_suffix(".pdf").read_bytes()[:4] == b"%PDF"
    side = json.loads(out.with_suffix(".json").read_text())
    assert [i["path"] for i in side["inputs"]] == [str(cfe), str(mfe)]
    assert side["inputs"][0]["sha256"]["episodes.csv"] == file_sha256(cfe / "episodes.csv")
    assert side["inputs"][0]["sha256"]["manifest.json"] == file_sha256(cfe / "manifest.json")
    # world "w", 100 steps: not the paper's Fig. 7, so its means are not drawn, and the figure says why
    assert side["paper_mean"] is None and not data["paper"]
    assert side["notes"] == ["the paper's means are not drawn: its Fig. 7 is of urban_circuit_practice_03 under its "
                             "protocol, and these runs are not"]
    assert sorted(p.name for p in out.parent.iterdir()) == ["fig7.json", "fig7.pdf", "fig7.png"]  # no temp files


def test_fig8_rolling_per_world_and_references(tmp_path):
    # worlds alternate a, b; A/T = area / 50 s: a: 1, 3, 5; b: 2, 4, 6
    eps = [{"world": w, "area": 50.0 * v} for v, w in zip([1, 2, 3, 4, 5, 6], "ababab")]
    t = train_run(tmp_path / "t", eps)
    t2 = train_run(tmp_path / "t2", eps[:4])
    ref = eval_run(tmp_path / "cfe", "camera-frontier", [{"world": "a", "area": 100.0}, {"world": "b", "area": 200.0},
                                                         {"world": "z", "area": 1.0}])
    data = plot_fig8([t, t2], tmp_path / "fig8.png", window=2, references=[ref])
    s = data["series"][str(t)]
    np.testing.assert_allclose(s[ALL]["mean"], [1, 1.5, 2.5, 3.5, 4.5, 5.5])
    np.testing.assert_allclose(s["a"]["mean"], [1, 2, 4]) and np.testing.assert_array_equal(s["a"]["episode"], [0, 2, 4])
    np.testing.assert_allclose(s["b"]["max"], [2, 4, 6])
    # CFE: 2 m^2/s on a, 4 on b (world z is not trained on); over the training worlds 3
    cfe_ref = data["references"]["CFE"]
    assert cfe_ref["world"] == {"a": 2.0, "b": 4.0} and cfe_ref["panel"] == {ALL: 3.0, "a": 2.0, "b": 4.0}
    assert cfe_ref["coverage"][ALL] == (2, 2) and data["panels"] == ["a", "b"] and data["by"] == "world"
    assert data["bound"] == pytest.approx(378.5398 / 50, rel=1e-6)
    assert len(data["series"]) == 2 and (tmp_path / "fig8.pdf").exists()


def test_compare_holds_the_last_area(tmp_path):
    c = np.array([[0, 1, 2, np.nan, np.nan], [0, 2, 4, 6, 8]], np.float32)
    np.testing.assert_array_equal(hold_last(c), [[0, 1, 2, 2, 2], [0, 2, 4, 6, 8]])
    a = eval_run(tmp_path / "a", "camera-frontier", [{"area": 100.0}, {"area": 20.0, "steps": 2, "collisions": 1},
                                                     {"area": 50.0}])
    b = eval_run(tmp_path / "b", "random", [{"area": 10.0, "steps": 10}])
    data = plot_compare([a, b], tmp_path / "c.png")
    assert data["view"] == "world" and data["notes"] == []
    cfe, rnd = data["panels"]["w"]
    np.testing.assert_allclose(cfe["rate"], [2.0, 0.4, 1.0])
    # at the end: areas 100, 20 (held after the crash), 50 -> median 50; quartiles 35 and 75
    assert cfe["median"][-1] == 50.0 and cfe["q25"][-1] == 35.0 and cfe["q75"][-1] == 75.0
    assert rnd["median"][-1] == pytest.approx(10.0) and cfe["bound"][-1] == pytest.approx(378.5398, rel=1e-6)


def test_sensitivity_paired_ratio(tmp_path):
    runs = []
    for lr, gain in ((100.0, 1.0), (10.0, 2.0)):
        eps = [{"world": w, "area": a, "start": (k, 0, 0), "episode": k} for k, (w, a) in
               enumerate([("u", 100.0), ("u", 50.0), ("t", 40.0), ("t", 80.0)])]
        runs.append(eval_run(tmp_path / f"c{lr:g}", "camera-frontier", [{**e, "area": e["area"] * gain} for e in eps],
                             sim={"lidar_range": lr}))
        runs.append(eval_run(tmp_path / f"m{lr:g}", "map-frontier", eps, sim={"lidar_range": lr}))
    cells = plot_sensitivity(runs, tmp_path / "s.png")
    by = {(c["lidar_range"], c["set"]): c for c in cells}
    # at 10 m CFE searches twice as much in every paired episode: ratio 2, interval [2, 2]
    c = by[(10.0, "all worlds")]
    assert c["ratio"] == 2.0 and c["paired"] and c["lo"] == pytest.approx(2.0) and c["hi"] == pytest.approx(2.0)
    assert by[(100.0, "u")]["ratio"] == 1.0 and by[(100.0, "u")]["cfe"].mean == pytest.approx(1.5)
    assert by[(10.0, "t")]["mfe"].n == 2 and by[(10.0, "all worlds")]["cfe"].n == 4
    side = json.loads((tmp_path / "s.json").read_text())
    assert len(side["inputs"]) == 4 and side["paper_ratio"] == pytest.approx(2.38 / 1.01)


def test_sensitivity_beams_and_refusals(tmp_path):
    eps = [{"world": "u", "area": 100.0, "start": (0, 0, 0)}, {"world": "u", "area": 60.0, "start": (1, 0, 0)}]
    runs = [eval_run(tmp_path / f"{m}{b}", m, [{**e, "area": e["area"] * (2 if m == "camera-frontier" and b == 360
                                                                           else 1)} for e in eps],
                     sim={"lidar_beams": b}) for m in ("camera-frontier", "map-frontier") for b in (36, 360)]
    cells = plot_sensitivity(runs, tmp_path / "s.png")
    assert [(c["lidar_range"], c["lidar_beams"], c["ratio"]) for c in cells if c["level"] == "world"] == [
        (100.0, 36, 1.0), (100.0, 360, 2.0)]
    other = eval_run(tmp_path / "long", "map-frontier", eps, sim={"max_steps": 200})
    with pytest.raises(AutosearchError, match="differ in max_steps besides the LiDAR"):
        plot_sensitivity([runs[0], other], tmp_path / "s2.png")
    assert not (tmp_path / "s2.png").exists()


def test_fig8_panels_per_curriculum_level(tmp_path):
    # 8 worlds (more than AUTO_WORLDS): panels per level; levels 0, 0, 1, 1, ... by episode
    eps = [{"world": f"w{k}", "area": 50.0 * (k + 1)} for k in range(8)]
    t = train_run(tmp_path / "t", eps)
    csv = (t / "episodes.csv").read_text().splitlines()
    rows = [csv[0]] + [",".join(r.split(",")[:5] + [str(i // 2)] + r.split(",")[6:]) for i, r in enumerate(csv[1:])]
    (t / "episodes.csv").write_text("\n".join(rows) + "\n")
    ref = eval_run(tmp_path / "r", "map-frontier", [{"world": "w0", "area": 50.0}, {"world": "w3", "area": 100.0}])
    data = plot_fig8([t], tmp_path / "f.png", window=2, references=[ref])
    assert data["by"] == "level" and data["panels"] == ["level 0", "level 1", "level 2", "level 3"]
    s = data["series"][str(t)]
    # level 1 holds w2 and w3: A/T 3 and 4 m^2/s
    np.testing.assert_allclose(s["level 1"]["mean"], [3.0, 3.5])
    mfe = data["references"]["MFE"]
    # the reference covers w0 (1 m^2/s) and w3 (2 m^2/s): level 0 -> 1, level 1 -> 2, all -> 1.5
    assert mfe["panel"] == {ALL: 1.5, "level 0": 1.0, "level 1": 2.0}
    assert mfe["coverage"][ALL] == (2, 8) and mfe["coverage"]["level 1"] == (1, 2)


def test_fig8_single_panel_keeps_title_and_legend_inside(tmp_path):
    # --panels all: one axes; the legend of two runs and the title were cut off at 5.2 in wide
    from toolkit.analysis.fig8 import draw_fig8

    t = train_run(tmp_path / "a_long_training_run_name", [{"world": "w0", "area": 50.0}] * 4)
    t2 = train_run(tmp_path / "another_long_training_run_name", [{"world": "w0", "area": 80.0}] * 4)
    data = plot_fig8([t, t2], tmp_path / "f.png", window=2, panels="all")
    fig = draw_fig8(data)
    renderer = fig.canvas.get_renderer()
    fig.canvas.draw()
    box = fig.bbox
    for artist in (fig.legends[0], fig._suptitle):
        ext = artist.get_window_extent(renderer)
        assert ext.x0 >= box.x0 - 1 and ext.x1 <= box.x1 + 1, type(artist).__name__


def test_fig7_beside_the_paper_on_its_world_and_protocol(tmp_path):
    # the paper's world, 1000 steps of 0.5 s from the world's start (helpers' SIM but the budget)
    paper = {"max_steps": 1000}
    cfe = eval_run(tmp_path / "cfe", "camera-frontier", [{"world": "urban_circuit_practice_03", "area": 1000.0}],
                   sim=paper)
    mfe = eval_run(tmp_path / "mfe", "map-frontier", [{"world": "urban_circuit_practice_03", "area": 500.0}], sim=paper)
    data = plot_fig7([cfe, mfe], tmp_path / "f.png")
    assert data["paper"] and data["notes"] == []
    assert json.loads((tmp_path / "f.json").read_text())["paper_mean"] == {"camera-frontier": 2.38,
                                                                          "map-frontier": 1.01}
    # MFE from random starts: not the protocol; and on another world
    for name, kw in (("rs", {"sim": {**paper, "random_start": True}}), ("other", {"sim": paper})):
        world = "urban_circuit_01" if name == "other" else "urban_circuit_practice_03"
        m = eval_run(tmp_path / name, "map-frontier", [{"world": world, "area": 500.0}], **kw)
        data = plot_fig7([cfe, m], tmp_path / f"{name}.png")
        assert not data["paper"] and json.loads((tmp_path / f"{name}.json").read_text())["paper_mean"] is None
        assert any("differ" in n for n in data["notes"]), data["notes"]


def test_compare_pools_many_worlds_per_kind_and_all(tmp_path):
    from tests.analysis.helpers import bank_of

    kinds = {**{f"t{k}": "tunnel" for k in range(4)}, **{f"u{k}": "urban" for k in range(4)}}
    bank = bank_of(tmp_path / "b.h5", kinds)
    # CFE: 50 m^2 on every tunnel (rate 1 m^2/s over 50 s) and 100 and 150 on each urban world (2, 3)
    cfe = eval_run(tmp_path / "cfe", "camera-frontier",
                   [{"world": w, "area": a} for w in kinds for a in ((50.0, 50.0) if w[0] == "t" else (100.0, 150.0))],
                   bank=bank)
    rnd = eval_run(tmp_path / "rnd", "random", [{"world": w, "area": 5.0} for w in kinds for _ in range(2)], bank=bank)
    data = plot_compare([cfe, rnd], tmp_path / "c.png")  # 8 worlds: pooled by default
    assert data["view"] == "pooled" and list(data["panels"]) == ["tunnel (4 worlds)", "urban (4 worlds)",
                                                                 "all 8 worlds"]
    (c, r), = [data["panels"]["urban (4 worlds)"]]
    assert c["group"].name == "CFE" and len(c["rate"]) == 8 and c["rate"].mean() == 2.5 and r["rate"].mean() == 0.1
    (c, r), = [data["panels"]["all 8 worlds"]]
    assert c["rate"].mean() == pytest.approx(1.75) and c["worlds"] == list(kinds)
    # the final area: 50 (x 8) and 100, 150 (x 4 each): median 75, upper quartile 112.5
    assert c["median"][-1] == 75.0 and c["q25"][-1] == 50.0 and c["q75"][-1] == 112.5
    side = json.loads((tmp_path / "c.json").read_text())
    assert side["view"] == "pooled" and side["notes"] == []
    s = side["panels"]["tunnel (4 worlds)"][0]
    assert (s["name"], s["episodes"], s["rate_mean"], s["searched_mean"]) == ("CFE", 8, 1.0, 50.0)
    assert side["panels"]["all 8 worlds"][0]["rate_mean"] == pytest.approx(1.75)
    # asked for: a panel per world
    data = plot_compare([cfe, rnd], tmp_path / "w.png", view="world")
    assert list(data["panels"]) == list(kinds) and data["panels"]["u0"][0]["rate"].tolist() == [2.0, 3.0]
    # few worlds are per world by default, pooled when asked (one kind: all worlds only)
    two = eval_run(tmp_path / "two", "camera-frontier", [{"world": "a", "area": 50.0}, {"world": "b", "area": 150.0}])
    assert list(plot_compare([two], tmp_path / "t.png")["panels"]) == ["a", "b"]
    pooled = plot_compare([two], tmp_path / "p.png", view="pooled")
    assert list(pooled["panels"]) == ["all 2 worlds"] and pooled["panels"]["all 2 worlds"][0]["rate"].mean() == 2.0


def test_compare_never_pools_different_worlds_side_by_side(tmp_path):
    from tests.analysis.helpers import bank_of

    kinds = {**{f"t{k}": "tunnel" for k in range(4)}, **{f"s{k}": "subt-urban" for k in range(3)}}
    bank = bank_of(tmp_path / "b.h5", kinds)
    cfe = eval_run(tmp_path / "cfe", "camera-frontier", [{"world": f"t{k}", "area": 50.0} for k in range(4)], bank=bank)
    mfe = eval_run(tmp_path / "mfe", "map-frontier", [{"world": f"s{k}", "area": 100.0} for k in range(3)], bank=bank)
    data = plot_compare([cfe, mfe], tmp_path / "c.png")
    # each kind holds one method's worlds; over all worlds CFE's tunnels would stand beside MFE's SubT
    assert list(data["panels"]) == ["tunnel (4 worlds)", "subt-urban (3 worlds)"]
    assert data["notes"] == [
        f"the runs ran on different worlds ({cfe} on 4 worlds: tunnel; {mfe} on 3 worlds: subt-urban): compare them "
        "only where they share worlds",
        "no pooled panel of all worlds: the runs ran on different worlds there ('plot compare --view world' shows "
        "each world)"]
    assert json.loads((tmp_path / "c.json").read_text())["notes"] == data["notes"]
    # without kinds (the bank is gone) nothing can be pooled: a panel per world, said so; pooled is refused
    cfe2 = eval_run(tmp_path / "cfe2", "camera-frontier", [{"world": f"t{k}", "area": 50.0} for k in range(4)])
    mfe2 = eval_run(tmp_path / "mfe2", "map-frontier", [{"world": f"s{k}", "area": 100.0} for k in range(3)])
    data = plot_compare([cfe2, mfe2], tmp_path / "d.png")
    assert data["view"] == "world" and len(data["panels"]) == 7 and "one panel per world" in data["notes"][-1]
    with pytest.raises(AutosearchError, match="pooling them over all worlds would set one method's worlds beside"):
        plot_compare([cfe2, mfe2], tmp_path / "e.png", view="pooled")
    assert not list(tmp_path.glob("e.*"))
