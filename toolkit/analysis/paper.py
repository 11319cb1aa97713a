"""The paper's reported figures (DESIGN.md section 1), named once for every table and
figure that sets ours beside them. All are search speeds A/T in m²/s."""

from __future__ import annotations

import math

from toolkit.analysis.metrics import bound_speed

#: (mean, max) search speed per method, as the paper reports them.
PAPER = {
    "camera-frontier": (2.38, 3.34),
    "map-frontier": (1.01, 1.85),
    "ppo": (4.72, 7.63),  # the paper's DRL (GA3C): mean of the last 50k training episodes, max
}
#: What the paper's numbers were measured on.
PAPER_WHERE = {
    "camera-frontier": "Fig. 7, Urban Circuit Practice 03 (ROS/Gazebo), alpha ~ U(0.25, 0.75)",
    "map-frontier": "Fig. 7, Urban Circuit Practice 03 (ROS/Gazebo), alpha ~ U(0, 1)",
    "ppo": "Fig. 8, GA3C training on 3 urban worlds (RobLearn), last 50k of ~550k episodes",
}
#: The physical bound at the paper's camera (5 m), top speed (0.6 m/s) and 500 s episodes.
PAPER_BOUND = float(bound_speed(5.0, 0.6, 500.0))
#: Why the paper's DRL maximum cannot be a full-length episode.
DRL_MAX_NOTE = (f"the paper's DRL maximum of 7.63 m²/s exceeds the physical bound of {PAPER_BOUND:.2f} m²/s for a "
                "500 s episode at 0.6 m/s with a 5 m camera, so it was most likely a short episode (A/T rewards "
                "ending early): compare search rates over the budget, not A/T maxima")
#: The world of the paper's Fig. 7: its frontier figures were measured there (our
#: SubT layout of it has schematic interiors).
PAPER_WORLD = "urban_circuit_practice_03"
#: The paper's protocol as simulator settings (DESIGN.md section 1): 1000 steps of
#: 0.5 s from the world's start, a 5 m camera of 90°, a 100 m LiDAR, a 0.35 m robot.
PAPER_SIM = {"max_steps": 1000, "dt": 0.5, "random_start": False, "camera_range": 5.0,
             "camera_fov": math.pi / 2, "lidar_range": 100.0, "robot_radius": 0.35}


def protocol_differences(sim: dict) -> list[str]:
    """The fields of ``PAPER_SIM`` on which the simulator config ``sim`` differs."""
    return [k for k, v in PAPER_SIM.items() if not (isinstance(sim.get(k), (int, float))
                                                    and abs(float(sim[k]) - float(v)) <= 1e-9 * max(1.0, abs(v)))]
