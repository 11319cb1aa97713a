"""Curriculum levels, promotion and demotion on synthetic episode statistics."""

import numpy as np
import pytest

from tests.rl.conftest import room
from toolkit.errors import AutosearchError
from toolkit.rl.curriculum import Curriculum, CurriculumConfig, build_levels, training_bank
from toolkit.worldgen.bank import WorldBank


def bank():
    worlds = [room("e10", difficulty=0.0), room("h10", difficulty=0.8), room("e12", difficulty=0.2, size=24),
              room("h12", difficulty=1.0, size=24)]
    sub = room("subt_x", split="")
    sub.kind = "subt-tunnel"
    held = room("ucp03", split="")
    held.kind = "subt-urban"
    return WorldBank([*worlds, sub, held])


def test_levels_by_size_then_difficulty_with_subt_on_top():
    levels = build_levels(bank(), CurriculumConfig(held_out=("ucp03",)))
    assert [lv.name for lv in levels] == ["10 m easy", "10 m hard", "12 m easy", "12 m hard", "SubT layouts"]
    assert [lv.worlds for lv in levels] == [[0], [1], [2], [3], [4]]  # the held-out SubT world is never drawn
    assert [lv.name for lv in build_levels(bank(), CurriculumConfig(subt_top=False))][-1] == "12 m hard"
    assert build_levels(bank(), CurriculumConfig(mode="none", held_out=("ucp03",)))[0].worlds == [0, 1, 2, 3, 4]
    paper = build_levels(bank(), CurriculumConfig(mode="paper", paper_worlds=("ucp03", "subt_x")))
    assert len(paper) == 1 and paper[0].worlds == [5, 4]


def test_test_split_is_refused():
    b = WorldBank([room("a"), room("b", split="test")])
    with pytest.raises(AutosearchError, match="test split: it is held out"):
        build_levels(b, CurriculumConfig())


def record(env, coverage=0.0, rate=0.0, collision=False, full=True):
    return {"env": env, "coverage": coverage, "search_rate": rate, "collision": collision, "full": full}


def test_promotion_and_demotion():
    cur = Curriculum(bank(), CurriculumConfig(promote_coverage=0.5, promote_rate=1.0, held_out=("ucp03",)), 4, 0)
    assert cur.level.tolist() == [0, 0, 0, 0]
    cur.update([record(0, coverage=0.6), record(1, rate=1.2), record(2, coverage=0.4, rate=0.9),
                record(3, coverage=0.9, collision=True)])
    assert cur.level.tolist() == [1, 1, 0, 0]  # coverage or rate promote; a collision never does
    cur.update([record(0, coverage=0.9, full=False)])  # a staggered (partial) episode does not count
    assert cur.level[0] == 1
    for _ in range(10):
        cur.update([record(0, coverage=0.9)])
    assert cur.level[0] == 4  # capped at the top level
    cur.update([record(0, collision=True), record(1, collision=True), record(1, collision=True)])
    assert cur.level[:2].tolist() == [3, 0]  # down one per collision, not below 0
    assert cur.histogram().tolist() == [3, 0, 0, 1, 0]
    no_demote = Curriculum(bank(), CurriculumConfig(demote_on_collision=False, held_out=()), 1, 0)
    no_demote.update([record(0, coverage=1.0), record(0, collision=True)])
    assert no_demote.level[0] == 1


def test_reset_hook_draws_worlds_of_the_level_and_state_round_trips():
    class FakeSim:
        next_world = np.zeros(3, np.int64)

    cur = Curriculum(bank(), CurriculumConfig(mode="none", held_out=("ucp03",)), 3, 5)
    sim = FakeSim()
    draws = []
    for _ in range(20):
        cur(np.arange(3), sim)
        draws += sim.next_world.tolist()
    assert set(draws) == {0, 1, 2, 3, 4}
    state = cur.state()
    a = [cur(np.arange(3), sim) or sim.next_world.tolist() for _ in range(5)]
    other = Curriculum(bank(), CurriculumConfig(mode="none", held_out=("ucp03",)), 3, 99)
    other.load_state(state)
    b = [other(np.arange(3), sim) or sim.next_world.tolist() for _ in range(5)]
    assert a == b
    with pytest.raises(AutosearchError, match="resume with the run's own settings"):
        Curriculum(bank(), CurriculumConfig(held_out=()), 5, 0).load_state(state)


def test_training_bank_takes_the_train_split_and_subt_layouts(banks):
    proc, subt = banks
    b = training_bank(str(proc), str(subt), CurriculumConfig(held_out=()))
    assert b.names == ["easy_a", "hard_a", "big_easy", "subt_a"]
    assert training_bank(str(proc), str(subt), CurriculumConfig(subt_top=False)).names == ["easy_a", "hard_a",
                                                                                            "big_easy"]
    assert training_bank(None, str(subt), CurriculumConfig(mode="paper", paper_worlds=("subt_a",))).names == ["subt_a"]


def test_review_draws_easier_levels():
    class FakeSim:
        next_world = np.zeros(1, np.int64)

    sim = FakeSim()
    for review, expect in ((0.0, {3}), (1.0, {0, 1, 2, 3})):
        cur = Curriculum(bank(), CurriculumConfig(review=review, held_out=("ucp03",)), 1, 0)
        cur.level[:] = 3  # "12 m hard", world 3
        seen = set()
        for _ in range(200):
            cur(np.arange(1), sim)
            seen.add(int(sim.next_world[0]))
        assert seen == expect  # levels 0..3 hold worlds 0..3, one each
    with pytest.raises(AutosearchError, match="review must be a probability"):
        CurriculumConfig(review=1.5)
