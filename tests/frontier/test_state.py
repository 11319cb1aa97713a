"""``toolkit.frontier.state``: the seam between the grouped arrays and numba (the
module's doc). A kernel's writes through a group's arrays reach the caller, from inside
the policy's parallel loop too; a group's fields cannot be assigned."""

import numba
import numpy as np
import pytest
from numba import njit

from tests.frontier.maps import F, O, map_view, plan_graph, robot_planes
from tests.frontier.test_policy import L_WORLD
from toolkit.frontier.blocks import build_graph
from toolkit.frontier.policy import FrontierPolicy
from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig


def test_a_kernels_writes_through_a_groups_arrays_reach_the_caller():
    # 2 x 4 cells, blocks of k = 2: block 0 cols 0..1, block 1 cols 2..3. (1, 2) is a
    # wall; block 1's other three cells join through (0, 3), so each block is one
    # component (label 1 everywhere but the wall), joined east along row 0 only
    # (bit 4 * 0 + 0); no block lies north. ``build_graph`` returns nothing: all it
    # finds it writes through the PlanGraph's arrays.
    codes = np.array([[F, F, F, F], [F, F, O, F]], np.uint8)
    known, occ = robot_planes(codes)
    m = map_view(known, occ, np.zeros_like(known), np.full(8, 9.0, np.float32), 2, 4)
    g = plan_graph(2, 4, 2)
    label, ncomp, mask_e, mask_n = g.label, g.ncomp, g.mask_e, g.mask_n  # the caller's own references
    assert build_graph(m, g, np.zeros(4, np.int64)) is None
    assert label.reshape(2, 4).tolist() == [[1, 1, 1, 1], [1, 1, 0, 1]]
    assert ncomp.tolist() == [1, 1] and mask_e.tolist() == [1, 0] and mask_n.tolist() == [0, 0]
    assert (g.rows, g.cols, g.k, g.brows, g.bcols) == (2, 4, 2, 1, 2)  # scalars: the values it was made with


def test_writes_inside_the_policys_parallel_loop_reach_the_caller():
    # ``frontier_actions`` runs act_env per env in a prange loop, which makes its views
    # and writes the planner state, the env maps and the actions through their fields.
    sim = BatchSim([L_WORLD], SimConfig(crop_size=0), num_envs=2, seed=3)
    policy = FrontierPolicy(sim, "camera-frontier", (0.5, 0.5))
    obs = sim.reset()
    policy.begin_episodes(np.arange(2), np.zeros(2, np.uint64))
    maps, st = policy._maps, policy.state
    assert maps.fresh.all() and not maps.clear.any()
    actions = policy.act(obs, sim)
    assert not maps.fresh.any() and maps.clear.max() > 0  # reset_env ran and wrote the clearance
    assert st.decisions.tolist() == [1, 1] and (st.waypoint >= 0).all() and (st.path_len > 0).all()
    assert st.since_plan.tolist() == [1, 1] and np.abs(actions).max() > 0


def test_a_groups_fields_cannot_be_assigned():
    g = plan_graph(2, 4, 2)
    with pytest.raises(AttributeError):
        g.k = 3
    if numba.config.DISABLE_JIT:
        return

    @njit
    def bump(graph):
        graph.k = 3

    with pytest.raises((numba.core.errors.NumbaError, NotImplementedError)):  # numba 0.68 fails in lowering
        bump(g)
