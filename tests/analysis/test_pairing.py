"""Episodes of two runs paired by world, episode id, seed and start, whatever their row
order; the ratios that use them."""

import numpy as np
import pytest

from tests.analysis.helpers import eval_run
from toolkit.analysis.metrics import episode_metrics
from toolkit.analysis.pairing import pair_episodes
from toolkit.analysis.runs import load_run
from toolkit.analysis.tables import groups, paired_ratio, summary_rows

EPS = [{"world": "u", "episode": 0, "area": 100.0, "start": (1, 1, 0)},
       {"world": "u", "episode": 2, "area": 50.0, "start": (2, 1, 0)},
       {"world": "t", "episode": 1, "area": 80.0, "start": (3, 1, 0)}]


def metrics(folder, method, eps, **kw):
    r = load_run(eval_run(folder, method, eps, **kw), "eval", "t")
    return r, episode_metrics(r.run.columns, r.sim)


def test_pairs_by_id_not_by_row(tmp_path):
    _, a = metrics(tmp_path / "a", "camera-frontier", EPS)
    # the same episodes, twice the area, rows in another order
    _, b = metrics(tmp_path / "b", "oracle-camera-frontier", [{**e, "area": 2 * e["area"]} for e in EPS[::-1]])
    p = pair_episodes(a, b)
    assert p and p.reason == ""
    # sorted by world then id: (t, 1), (u, 0), (u, 2); rows 2, 0, 1 of a and 0, 2, 1 of b
    assert p.a.tolist() == [2, 0, 1] and p.b.tolist() == [0, 2, 1]
    np.testing.assert_array_equal(a.area[p.a] * 2, b.area[p.b])
    # every paired resample has the ratio 0.5 exactly; unpaired, the areas' spread widens it
    r = paired_ratio(a.area, b.area, p, a.world)
    assert r["paired"] and r["ratio"] == 0.5 and r["lo"] == pytest.approx(0.5) and r["hi"] == pytest.approx(0.5)


def test_oracle_fraction_pairs_runs_written_in_another_order(tmp_path):
    a, _ = metrics(tmp_path / "a", "camera-frontier", EPS)
    o, _ = metrics(tmp_path / "o", "oracle-camera-frontier", [{**e, "area": 2 * e["area"]} for e in EPS[::-1]])
    rows = summary_rows(groups([a, o]))
    # world u: CFE 100 and 50 against the oracle's 200 and 100: exactly half, paired
    u = next(r for r in rows if r["world"] == "u" and r["method"] == "camera-frontier")
    assert u["oracle"]["paired"] and u["oracle"]["ratio"] == 0.5 and u["oracle"]["hi"] == pytest.approx(0.5)


@pytest.mark.parametrize("change, reason", [
    ({"seed": 7}, "different seeds"),
    ({"start": (9, 9, 0)}, "start poses differ"),
    ({"episode": 5}, "different worlds or episodes"),
    ({"world": "z"}, "different worlds or episodes"),
])
def test_what_does_not_pair(tmp_path, change, reason):
    _, a = metrics(tmp_path / "a", "camera-frontier", EPS)
    seed = change.get("seed", 0)
    other = [dict(EPS[0], **{k: v for k, v in change.items() if k != "seed"})] + EPS[1:]
    _, b = metrics(tmp_path / "b", "map-frontier", other, seed=seed)
    p = pair_episodes(a, b)
    assert not p and reason in p.reason and p.a.size == 0
    r = paired_ratio(a.area, b.area, p)
    assert not r["paired"]
    _, fewer = metrics(tmp_path / "c", "map-frontier", EPS[:2])
    assert "different worlds or episodes" in pair_episodes(a, fewer).reason
