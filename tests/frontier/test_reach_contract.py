"""The planners give up only when the robot truly cannot go on.

Contract: from random starts, an episode of a frontier planner (camera and map
frontier, their oracles, the frontier guide of ``guide-follower`` and of guided
policies) that ends ``exhausted`` has searched at least 95 % of the simulator's
searchable area for its start (the coverage denominator); one that ends
``map complete`` (map frontier's paper rule) leaves no frontier of the robot's map
that the robot could reach, by a slow reference of the simulator's own rule (the disc
fits at a cell centre, 4-connected moves); and none collides. On rooms joined by
doorways from 0.72 m (just over the robot's 0.70 m) to 1.5 m wide, at the real maps'
resolutions (the default run), and on every map of ``../shared/maps`` at its native
resolution (slow).
"""

import numpy as np
import pytest
from scipy import ndimage

from tests.frontier.doors import DOORS, rooms_with_doors
from toolkit.evaluate.config import EvalConfig
from toolkit.evaluate.runner import Observer, run_eval
from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.importers import import_world
from toolkit.worldgen.world import disc_fits

PLANNERS = ("camera-frontier", "map-frontier", "oracle-camera-frontier", "oracle-map-frontier", "guide-follower")
_FOUR = ndimage.generate_binary_structure(2, 1)


def reachable_frontier(sim: BatchSim, env: int, truth=None) -> int:
    """Frontier cells of env ``env``'s map (free beside unknown: the planners' map
    frontier, where free is crossed by the LiDAR or searched by the camera and unknown
    neither) that the robot could reach by the simulator's rule on that map: cell
    centres at least the radius from every known obstacle cell's square (a lower bound
    of that distance: the centre distance less half a cell's diagonal), 4-connected
    from the robot's cell through free cells. An oracle plans on the ground truth
    ``truth`` (a World): the disc must fit there too."""
    m = sim.layer(env, "map")
    searched = sim.layer(env, "searched")
    res = float(sim.store.res[sim.world[env]])
    occupied = m == 2
    free = (m == 1) | (searched & ~occupied)
    clear = ndimage.distance_transform_edt(~occupied) * res - res / np.sqrt(2)
    fits = free & (clear >= sim.config.robot_radius)
    if truth is not None:
        fits &= disc_fits(truth.grid, sim.config.robot_radius, truth.resolution)
    ox, oy = sim.store.origin[sim.world[env]]
    r, c = int((sim.pose[env, 1] - oy) / res), int((sim.pose[env, 0] - ox) / res)
    labels, _ = ndimage.label(fits, structure=_FOUR)
    if labels[r, c] == 0:
        return 0
    unknown_beside = ndimage.binary_dilation((m == 0) & ~searched, structure=_FOUR)
    return int(np.count_nonzero((labels == labels[r, c]) & unknown_beside & free))


class MapsAtTheEnd(Observer):
    """Counts each finished episode's reachable frontier (``reachable_frontier``; on
    the ground truth of ``bank``'s worlds too for an oracle)."""

    def __init__(self, bank: WorldBank | None = None):
        self.bank = bank
        self.frontier: dict[int, int] = {}

    def finished(self, ends, obs, sim) -> None:
        for e in ends:
            truth = None if self.bank is None else self.bank[e.world]
            self.frontier[e.episode] = reachable_frontier(sim, e.slot, truth)


def check_contract(bank: WorldBank, method: str, episodes: int, max_steps: int) -> list[dict]:
    cfg = EvalConfig(method=method, alpha_range=(0.5, 0.5), worlds="unused.h5", episodes=episodes, envs=8, seed=3,
                     sim=SimConfig(max_steps=max_steps, random_start=True))
    ends = MapsAtTheEnd(bank if method.startswith("oracle") else None)
    rows = run_eval(cfg, bank, observers=[ends]).rows
    for r in rows:
        where = f"{method} on {r['world']}, episode {r['episode']} from ({r['start_x']:.2f}, {r['start_y']:.2f})"
        assert r["collisions"] == 0, where
        if r["end_reason"] == "exhausted":
            assert r["coverage"] >= 0.95, f"{where}: gave up at coverage {r['coverage']:.3f}"
        if r["end_reason"] == "map complete":
            assert method in ("map-frontier", "oracle-map-frontier"), where
            assert ends.frontier[r["episode"]] == 0, f"{where}: 'map complete' with a reachable frontier left"
    return rows


@pytest.fixture(scope="module")
def door_bank():
    return WorldBank([rooms_with_doors(width, res) for width, res in DOORS])


@pytest.mark.jit_only
@pytest.mark.parametrize("method", PLANNERS)
def test_planners_pass_every_doorway_the_robot_fits(door_bank, method):
    rows = check_contract(door_bank, method, episodes=2, max_steps=600)
    # every robot reaches all three rooms behind every doorway (one room is a third of
    # the area; map frontier stops once its LiDAR map is complete); guide-follower,
    # behind the safety stop, passes the doorways under 1.2 m by its ``NarrowPass``
    for r in rows:
        assert r["coverage"] >= 0.75, f"{method} on {r['world']}: coverage {r['coverage']:.3f}"


@pytest.mark.slow
@pytest.mark.parametrize("method", PLANNERS)
def test_planners_keep_going_on_every_shared_map(shared_dir, method):
    worlds = [import_world(y) for y in sorted((shared_dir / "maps").glob("*/*.yaml"))]
    for k, w in enumerate(worlds):
        w.name = f"{w.name}_{k}"
    check_contract(WorldBank(worlds), method, episodes=16, max_steps=1000)
