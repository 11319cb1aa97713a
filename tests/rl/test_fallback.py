"""``ppo-fallback``'s hand-over rule by hand and against a per-env reference written from
its definition (the end-to-end runs are in test_train_cli)."""

import numpy as np
import pytest

from toolkit.errors import AutosearchError
from toolkit.rl.fallback import HandOver
from toolkit.rollout.config import FallbackConfig


def test_hand_over_by_hand():
    # dt 0.5 s, window 1.5 s = 3 of the policy's steps; 1 m² cells; stalled under 2 m²
    # in a window; the planner hands back after 5 m².
    hand = HandOver(1, FallbackConfig(window_s=1.5, stall_m2=2.0, handback_m2=5.0), 0.5)
    cells = [0, 1, 2, 3, 3, 3, 5, 8, 8, 8, 8, 8]
    # steps 0-2 fill the window; step 3 gained 3 - 0, step 4 3 - 1 = 2 (not under 2);
    # step 5 gained 3 - 2 = 1: the planner drives from it; at step 7 it has 8 - 3 = 5
    # and hands back; the policy's new window is steps 7-9, so step 10 (8 - 8 = 0) stalls.
    driving = [bool(hand.update(np.array([c]), np.ones(1), np.zeros(1, bool))[0]) for c in cells]
    assert driving == [False] * 5 + [True, True] + [False] * 3 + [True, True]
    hand.begin(np.array([0]))
    assert not hand.planner[0]
    # a planner with no goal left hands back at once
    hand = HandOver(1, FallbackConfig(window_s=0.5, stall_m2=1.0, handback_m2=100.0), 0.5)
    got = [bool(hand.update(np.array([0]), np.ones(1), np.array([k == 2]))[0]) for k in range(4)]
    assert got == [False, True, False, True]


def reference(cells, exhausted, cell_m2, window, stall, handback):
    """Who drives one env's episode, step by step, from the rule's words."""
    planner, own, mark, out = False, [], 0, []
    for c, ex in zip(cells, exhausted):
        if planner and ((c - mark) * cell_m2 >= handback or ex):
            planner, own = False, []  # a fresh window for the policy
        if not planner:
            if len(own) >= window and (c - own[-window]) * cell_m2 < stall:
                planner, mark = True, c
            own.append(c)
        out.append(planner)
    return out


def test_hand_over_against_the_reference():
    rng = np.random.default_rng(3)
    n, steps, episodes = 7, 60, 3
    rule = FallbackConfig(window_s=2.0, stall_m2=1.0, handback_m2=3.0)
    hand = HandOver(n, rule, 0.5)
    cell_m2 = rng.choice([0.25, 1.0, 0.0025], n)
    for _ in range(episodes):
        hand.begin(np.arange(n))
        gains = rng.choice([0, 0, 0, 0, 1, 2, 4, 400], (steps, n))
        cells = np.cumsum(gains, axis=0)
        exhausted = rng.random((steps, n)) < 0.05
        got = np.array([hand.update(cells[t], cell_m2, exhausted[t]).copy() for t in range(steps)])
        for i in range(n):
            want = reference(cells[:, i], exhausted[:, i], cell_m2[i], 4, 1.0, 3.0)
            assert got[:, i].tolist() == want, i
        assert got.any() and not got.all()  # both drove


def test_bad_fallback_settings():
    with pytest.raises(AutosearchError, match="window_s and handback_m2 must be positive"):
        FallbackConfig(window_s=0.0)
    with pytest.raises(AutosearchError, match="stall_m2 non-negative"):
        FallbackConfig(stall_m2=-1.0)
