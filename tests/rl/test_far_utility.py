"""``selector.far_utility``: the candidates' far utilities travel with decision datasets
and checkpoints, and a selector refuses decisions recorded with another radius (what
lacks the setting: ``test_selector_driver``)."""

import dataclasses

import numpy as np
import pytest

from tests.rl.conftest import SIM, collect_decisions
from toolkit.dataset.config import DecisionRecording
from toolkit.errors import AutosearchError
from toolkit.frontier.decision import CANDIDATE_FEATURES, FAR_FEATURES
from toolkit.rl.selector_config import SelectorConfig, group_shapes


def test_a_far_radius_adds_two_features():
    near = SelectorConfig(method="camera-frontier", candidates=8)
    far = dataclasses.replace(near, far_utility=15.0)
    assert group_shapes(near)["candidates"] == (8, len(CANDIDATE_FEATURES))
    assert group_shapes(far)["candidates"] == (8, len(CANDIDATE_FEATURES) + 2)
    with pytest.raises(AutosearchError, match="selector.far_utility must be 0 .off. or more"):
        SelectorConfig(method="camera-frontier", far_utility=-1.0)


def test_collect_records_the_far_utilities_and_a_selector_refuses_another_radius(banks, tmp_path):
    from toolkit.dataset.reader import RolloutReader
    from toolkit.dataset.validate import validate
    from toolkit.rl.selector_bc import check_datasets

    proc, _ = banks
    out = tmp_path / "far-dec-v0"
    r = collect_decisions(proc, out, "decisions.far_utility=6")
    assert r.exit_code == 0, r.output
    assert validate(out).ok, validate(out).problems
    with RolloutReader(out) as reader:
        meta = reader.metadata["decisions"]
        assert meta["far_utility"] == 6.0 and meta["candidate_features"] == list(CANDIDATE_FEATURES + FAR_FEATURES)
        ep = next(iter(reader.episodes()))
        cands = ep.observations["candidates"]
        assert cands.shape[1:] == (8, len(CANDIDATE_FEATURES) + 2)
        real = ep.observations["candidate_mask"] > 0.5
        far = cands[..., len(CANDIDATE_FEATURES):][real]
        assert ((far >= 0) & (far <= 1)).all() and far.max() > 0  # shares of cells
    sel = SelectorConfig(method="camera-frontier", alpha=0.25, candidates=8, interval=5, far_utility=6.0)
    sim_cfg = dataclasses.replace(SIM, lidar_beams=16, max_steps=30)
    check_datasets([out], sel, sim_cfg)
    with pytest.raises(AutosearchError, match=r"far_utility 6.0 \(dataset\) vs 0.0"):
        check_datasets([out], dataclasses.replace(sel, far_utility=0.0), sim_cfg)
    with pytest.raises(AutosearchError, match="far_utility >= 0"):  # the CLI's refusal: test_selector_driver's
        DecisionRecording(candidates=8, far_utility=-2.0)


def test_a_selector_with_far_utilities_observes_them(banks):
    from toolkit.rl.decisions import SelectorDriver
    from toolkit.sim.batch import BatchSim
    from toolkit.worldgen.bank import WorldBank

    sim = BatchSim(WorldBank.load(banks[0]), dataclasses.replace(SIM, max_steps=40), num_envs=2, seed=1)
    sel = SelectorConfig(method="camera-frontier", candidates=8, interval=5, far_utility=6.0)
    driver = SelectorDriver(sim, sel)
    sim.reset()
    driver.begin_episodes(np.arange(2))
    obs = driver.observe(sim, np.ones(2, bool))
    assert tuple(obs["candidates"].shape) == (2, 8, len(CANDIDATE_FEATURES) + 2)
    real = obs["candidate_mask"].numpy() > 0.5
    assert (obs["candidates"].numpy()[..., len(CANDIDATE_FEATURES) + 1][real] > 0).any()  # unknown beyond 5 m
