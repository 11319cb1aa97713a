"""The settings of a learned frontier selector (``TrainConfig.selector``) and the
shapes of what it observes; light to import (no torch), for configs and checks.

Observation groups (batch first, float32): ``candidates`` [N, K, F] (the candidates'
``toolkit.frontier.decision.candidate_features(far_utility)``), ``candidate_mask`` [N, K] and
``decision`` [N, G] (``DECISION_FEATURES``: elapsed fraction of the episode, m²
searched so far in hundreds, log(1 + candidates) / 7, 1 where the candidates were cut
to K).
"""

from __future__ import annotations

import dataclasses

from toolkit.errors import AutosearchError
from toolkit.frontier.decision import (CANDIDATE_FEATURES, CANDIDATES, DECISION, DECISION_FEATURES, DRIVERS, MASK,
                                      PRIVILEGED, PRIVILEGED_FEATURES, candidate_features)
from toolkit.settings import from_mapping
from toolkit.sim.observation import SPEC_FIELDS

#: The observation groups of a selector, in the order its model reads them.
GROUPS = (CANDIDATES, MASK, DECISION)

#: What a selector's decisions depend on: not the crops, which it never reads.
SELECTOR_SPEC = tuple(f for f in SPEC_FIELDS if not f.startswith("crop_"))


@dataclasses.dataclass(frozen=True)
class SelectorConfig:
    """A learned frontier selector (``TrainConfig.selector``; ``method: none``: off)."""

    method: str = "none"
    """``camera-frontier`` or ``map-frontier``: the planner whose candidates are chosen
    among (and which drives); ``none``: train the end-to-end policy instead."""
    alpha: float = 0.25
    """The planner's alpha: its own choices (the clone's target, the ``expert``) and its
    choices between decisions."""
    candidates: int = 32
    """K, the most candidates a decision shows (more are cut, keeping the planner's
    choice at every alpha: ``toolkit.frontier.decision``)."""
    spacing: float = 2.0
    """Candidates kept after the planner's choices lie at least this far apart, m."""
    interval: int = 10
    """Steps between decisions (the planner's ``replan_interval``)."""
    dim: int = 64
    """Token width of the attention model."""
    heads: int = 4
    """Attention heads."""
    layers: int = 2
    """Self-attention layers."""
    driver: str = "planner"
    """Who drives the chosen candidate's path: ``planner``, the planner's own follower
    (its costmap margin, its waypoint deadlines); ``guide``, ``guide-follower``'s
    controller over a frontier guide of this method and alpha (``GuideConfig``'s
    defaults but ``replan_interval`` = ``interval``), which heads along the path
    without stopping at its cells, behind the safety stop with its way through
    doorways (``toolkit.frontier.passage``). The candidates are those of the driving
    planner's maps either way."""
    clearance: float = 0.3
    """The ``guide`` driver's path keeps this far from known obstacles beyond the
    robot's radius where it can, m (``GuideConfig.clearance``: a preference; the
    ``planner`` driver keeps the planners' ``frontier.clearance``). Selectors saved
    before the setting were driven at 0.3."""
    far_utility: float = 0.0
    """Each candidate also shows its camera and map utility over the 8 x 8 tiles within
    this many metres (``FAR_FEATURES``): what lies beyond the camera's 5 m of it; 0:
    not shown (selectors saved before the setting)."""
    privileged_critic: bool = False
    """The critic also reads ``PRIVILEGED_FEATURES`` (the world's reachable area and what
    of it is left to search: ground truth the actor never sees), so that its values
    need not guess how much a world holds."""

    def __post_init__(self) -> None:
        if self.method not in ("none", "camera-frontier", "map-frontier"):
            raise AutosearchError(f"selector.method {self.method!r}: use none, camera-frontier or map-frontier")
        if not 0.0 <= self.alpha <= 1.0:
            raise AutosearchError(f"selector.alpha must lie in [0, 1], got {self.alpha!r}")
        if self.candidates < 1 or self.interval < 1 or self.layers < 1 or self.heads < 1:
            raise AutosearchError("selector needs candidates, interval, heads and layers >= 1")
        if self.dim < 1 or self.dim % self.heads:
            raise AutosearchError(f"selector.dim ({self.dim}) must be a positive multiple of selector.heads "
                                  f"({self.heads})")
        if self.driver not in DRIVERS:
            raise AutosearchError(f"selector.driver {self.driver!r}: use {' or '.join(DRIVERS)}")
        if not self.clearance >= 0:
            raise AutosearchError(f"selector.clearance must be 0 or more, got {self.clearance!r}")
        if not self.spacing >= 0:
            raise AutosearchError(f"selector.spacing must be 0 or more, got {self.spacing!r}")
        if not self.far_utility >= 0:
            raise AutosearchError(f"selector.far_utility must be 0 (off) or more, m, got {self.far_utility!r}")

    @property
    def enabled(self) -> bool:
        return self.method != "none"


def group_shapes(cfg: SelectorConfig) -> dict[str, tuple[int, ...]]:
    """Each observation group's shape per env."""
    k = cfg.candidates
    shapes = {CANDIDATES: (k, len(candidate_features(cfg.far_utility))), MASK: (k,),
              DECISION: (len(DECISION_FEATURES),)}
    if cfg.privileged_critic:
        shapes[PRIVILEGED] = (len(PRIVILEGED_FEATURES),)
    return shapes


def critic_groups(cfg: SelectorConfig) -> tuple[str, ...]:
    """The observation groups a selector's critic reads."""
    return GROUPS + ((PRIVILEGED,) if cfg.privileged_critic else ())


def checkpoint_selector(ckpt: dict) -> SelectorConfig:
    """The selector a checkpoint was trained as (``method: none`` for other policies)."""
    return from_mapping(SelectorConfig, ckpt["config"].get("selector") or {}, "selector")
