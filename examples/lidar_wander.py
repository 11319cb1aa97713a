"""A search method of your own, as a plugin: ``lidar-wander`` drives ahead and turns
towards the most open direction of its last LiDAR scan.

Run it as any built-in method (no change to the toolkit):

    autosearch eval --plugin examples/lidar_wander.py --method lidar-wander \
        --config data/configs/heldout_procedural.yaml --out runs/wander

or, from a package of your own, name it in the package's metadata so that every
``autosearch`` command finds it without ``--plugin`` (``pyproject.toml``)::

    [project.entry-points."autosearch.methods"]
    lidar-wander = "my_package.wander:METHOD"
"""

from __future__ import annotations

import numpy as np

from toolkit.methods import Method, register
from toolkit.policy import BasePolicy


class LidarWander(BasePolicy):
    """Every env at once: v from the clearance ahead, w towards the longest beam."""

    def __init__(self, sim):
        c = sim.config
        self.v_max, self.w_max = c.v_max, c.w_max
        beams = 2 * np.pi * np.arange(c.lidar_beams) / c.lidar_beams
        self.bearing = np.arctan2(np.sin(beams), np.cos(beams))  # beam b's angle from the heading, in (-pi, pi]
        self.ahead = np.abs(self.bearing) < np.pi / 6
        self.range = c.lidar_range

    def act(self, obs, sim):
        scan = obs["lidar"] * self.range  # metres
        best = self.bearing[np.argmax(scan, axis=1)]
        clear = scan[:, self.ahead].min(axis=1)
        v = np.clip((clear - 0.6) / 2.0, 0.0, 1.0) * self.v_max
        w = np.clip(2.0 * best, -self.w_max, self.w_max)
        return np.stack([v, w], axis=1)


def build(sim, cfg):
    """The method registry's builder: ``build(sim, cfg) -> Policy``."""
    return LidarWander(sim)


METHOD = register(Method("lidar-wander", "drives ahead, turning towards the longest beam of its last scan",
                         f"{__name__}:build"))
