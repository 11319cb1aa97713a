"""Seconds an env's step spends in each of its parts, summed until taken: what
``bench train`` splits the simulator's share of an iteration by, so that a loop whose
time goes to Python between the kernels shows it.

Parts (``PARTS``): ``simulator`` (``BatchSim.step``), ``planner`` (a decision env's
driver: the planner's plans and its follower's control), ``candidates`` (a decision
env's candidates and their features, the decision kernel), ``guide`` (a guided env's
frontier guide and safety stop). An env times only the parts it has.
"""

from __future__ import annotations

SIMULATOR, PLANNER, CANDIDATES, GUIDE = "simulator", "planner", "candidates", "guide"

#: Every part, in the order reports list them, with what a report calls it.
PARTS = {
    SIMULATOR: "simulator (BatchSim.step)",
    PLANNER: "planner and follower",
    CANDIDATES: "candidates and features",
    GUIDE: "frontier guide and safety stop",
}


class StepParts:
    """Seconds per part (``PARTS``' keys), added by the env and taken by the trainer."""

    def __init__(self, *names: str):
        unknown = [n for n in names if n not in PARTS]
        if unknown:
            raise ValueError(f"unknown step parts {unknown}; known: {list(PARTS)}")
        self.seconds = dict.fromkeys(names, 0.0)

    def add(self, name: str, seconds: float) -> None:
        self.seconds[name] += seconds

    def take(self) -> dict[str, float]:
        """The seconds summed since the last take; the sums start again at 0."""
        out = dict(self.seconds)
        for name in self.seconds:
            self.seconds[name] = 0.0
        return out
