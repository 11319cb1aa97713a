"""The planner's decisions laid open (``toolkit.frontier.decision``) on shipped
procedural worlds: the candidate the kernel names as the planner's own is the one the
planner then chooses, a handed-back choice is taken, and the cut to K keeps every
candidate that is best at some alpha."""

import numpy as np
import pytest

from toolkit.frontier import decision
from toolkit.frontier.policy import FrontierPolicy
from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.worldgen.bank import WorldBank


@pytest.fixture(scope="module")
def worlds():
    bank = WorldBank.load("data/worlds/procedural.h5")
    return [w for w in bank if w.split == "test"][:4]


def run(worlds, steps, every, on_decision, method="camera-frontier", alpha=0.25):
    n = len(worlds)
    sim = BatchSim(worlds, SimConfig(max_steps=400), num_envs=n, seed=3, world_ids=np.arange(n), autoreset=False)
    pol = FrontierPolicy(sim, method, (alpha, alpha))
    obs = sim.reset()
    pol.begin_episodes(np.arange(n), np.zeros(n, np.uint64))
    for t in range(steps):
        if t % every == 0:
            on_decision(t, pol, sim)
        obs, *_ = sim.step(pol.act(obs, sim))
    return pol


@pytest.mark.parametrize("method", ["camera-frontier", "map-frontier"])
def test_the_named_choice_is_the_planners_and_a_handed_back_one_is_taken(worlds, method):
    out = decision.allocate(len(worlds), 8)
    rng = np.random.default_rng(0)
    seen = {"own": 0, "forced": 0}

    def check(t, pol, sim):
        rows = np.ones(len(worlds), bool)
        decision.decide_rows(pol, sim, rows, out)
        real = out.cells[:, 0] >= 0
        assert real.any()
        assert (out.mask[real].sum(1) == np.minimum(out.count[real], 8)).all()
        if t % 20 == 0:  # the planner chooses for itself, now
            pol.state.since_plan[:] = 10 ** 6
            pol.act(None, sim)
            want = out.cells[np.arange(len(worlds)), out.expert]
            assert (pol.state.waypoint[real] == want[real]).all()
            seen["own"] += int(real.sum())
        else:
            picks = np.array([rng.integers(0, int(m.sum())) for m in out.mask])
            decision.force(pol, out, rows, picks)
            pol.act(None, sim)
            want = out.cells[np.arange(len(worlds)), picks]
            assert (pol.state.waypoint[real] == want[real]).all()
            assert (pol.state.forced == -1).all()  # a choice is used once
            seen["forced"] += int(real.sum())

    run(worlds, 200, 10, check, method)
    assert seen["own"] >= 30 and seen["forced"] >= 30


def first_best(alpha, d, u):
    f = alpha * d + (1 - alpha) * (1 - u)
    return int(np.flatnonzero(f == f.min())[0])


def test_the_cut_keeps_the_best_candidate_of_every_alpha(worlds):
    k = 12
    full = decision.allocate(len(worlds), 4096)
    cut = decision.allocate(len(worlds), k)
    checked = {"cut": 0}
    col = {name: j for j, name in enumerate(decision.CANDIDATE_FEATURES)}

    def check(t, pol, sim):
        rows = np.ones(len(worlds), bool)
        decision.decide_rows(pol, sim, rows, full)
        decision.decide_rows(pol, sim, rows, cut)  # the same state: deciding changes nothing
        for i in range(len(worlds)):
            n = int(full.count[i])
            assert cut.count[i] == n and n <= 4096
            if n <= k:
                assert (cut.cells[i, :n] == full.cells[i, :n]).all()
                continue
            checked["cut"] += 1
            d = full.feats[i, :n, col["path_d"]].astype(np.float64)
            u = full.feats[i, :n, col["camera_u"]].astype(np.float64)
            kept = set(cut.cells[i].tolist())
            assert len(kept) == k and cut.cells[i, cut.expert[i]] == full.cells[i, full.expert[i]]
            for a in np.linspace(0, 1, 101):
                # float32 features: compare by value, not index, near ties
                f = a * d + (1 - a) * (1 - u)
                best = np.flatnonzero(f <= f.min() + 1e-6)
                assert any(full.cells[i, j] in kept for j in best), (t, i, a)
            # the feature alphas' bests are flagged on the kept rows
            for q, a in enumerate(decision.FEATURE_ALPHAS):
                flag = cut.feats[i, :, col["best_025"] + q]
                assert flag.sum() == 1

    run(worlds, 150, 15, check)
    assert checked["cut"] >= 10


def test_an_env_with_nothing_to_choose_shows_the_placeholder(worlds):
    out = decision.allocate(len(worlds), 4)

    def check(t, pol, sim):
        if t == 30:
            pol.state.exhausted[1] = True
            decision.decide_rows(pol, sim, np.ones(len(worlds), bool), out)
            assert out.cells[1, 0] == -1 and out.mask[1].tolist() == [1, 0, 0, 0] and out.count[1] == 0
            assert out.feats[1, 0, decision.CANDIDATE_FEATURES.index("none")] == 1
            decision.force(pol, out, np.ones(len(worlds), bool), np.zeros(len(worlds), np.int64))
            assert pol.state.forced[1] == -1  # the planner keeps its own rules
            pol.state.exhausted[1] = False

    run(worlds, 40, 10, check)


def test_a_far_radius_adds_the_far_utilities_of_the_kept_candidates_and_changes_nothing_else(worlds):
    from tests.frontier.maps import map_view
    from toolkit.frontier.candidates import far_utilities

    base = len(decision.CANDIDATE_FEATURES)
    near = decision.allocate(len(worlds), 8)
    far = decision.allocate(len(worlds), 8, far_utility=15.0)
    assert far.feats.shape[2] == base + 2 and decision.candidate_features(15.0)[base:] == decision.FAR_FEATURES
    # 15 m in tiles of 8 cells: 3.75 -> 4 at 0.5 m, 18.75 -> 19 at 0.1 m, 0 under 2 m at 0.5 m
    assert (decision.far_tiles(15.0, 0.5), decision.far_tiles(15.0, 0.1), decision.far_tiles(1.9, 0.5)) == (4, 19, 0)
    checked = {"rows": 0}

    def check(t, pol, sim):
        rows = np.ones(len(worlds), bool)
        decision.decide_rows(pol, sim, rows, near)
        decision.decide_rows(pol, sim, rows, far, far_utility=15.0)
        assert np.array_equal(near.feats, far.feats[:, :, :base]) and np.array_equal(near.cells, far.cells)
        assert np.array_equal(near.expert, far.expert) and np.array_equal(near.mask, far.mask)
        for i in range(len(worlds)):
            n = int(near.mask[i].sum())
            if near.cells[i, 0] < 0:
                continue
            w = sim.world[i]
            rows_, cols_ = int(sim.store.rows[w]), int(sim.store.cols[w])
            m = map_view(sim.planes.known[i], sim.planes.occupied[i], sim.planes.searched[i],
                         np.zeros(rows_ * cols_, np.float32), rows_, cols_)
            cam, unk = np.empty(n), np.empty(n)
            far_utilities(m, near.cells[i, :n].copy(), n, 4, cam, unk)
            assert np.array_equal(far.feats[i, :n, base], cam.astype(np.float32))
            assert np.array_equal(far.feats[i, :n, base + 1], unk.astype(np.float32))
            assert (far.feats[i, n:, base:] == 0).all()
            checked["rows"] += 1

    run(worlds, 60, 20, check)
    assert checked["rows"] >= 8
