"""``CollectConfig``: what a collection runs (a method, its alphas, worlds, episodes,
shards, an expert's labels, a guide's values, decisions in place of steps), loadable from a protocol file in
``data/configs/`` and overridable from the CLI."""

from __future__ import annotations

import dataclasses
import os
from typing import Any

from toolkit.dataset import schema
from toolkit.errors import AutosearchError
from toolkit.frontier.decision import DRIVERS
from toolkit.frontier.guide import GuideConfig
from toolkit.memory import check_fits
from toolkit.methods import get_method, method_names
from toolkit.rollout.config import RolloutConfig, build_config, resolve_settings
from toolkit.settings import convert
from toolkit.worldgen.bank import WorldBank


#: The methods whose decisions ``collect --decisions`` records: the planners choose
#: their own candidates, a learned selector its checkpoint's.
DECISION_METHODS = ("camera-frontier", "map-frontier", "ppo-frontier")


@dataclasses.dataclass(frozen=True)
class DecisionRecording:
    """Decision-level rollouts (``collect --decisions K``): one dataset step per planning
    decision, as a learned frontier selector sees it (``toolkit.rl.decisions``)."""

    candidates: int = 0
    """K, the most candidates a decision shows (a selector's ``selector.candidates``);
    0: record every simulator step instead."""
    interval: int = 10
    """Simulator steps between decisions (a selector's ``selector.interval``)."""
    spacing: float = 2.0
    """Candidates kept after the planner's choices lie this far apart, m (a selector's
    ``selector.spacing``)."""
    driver: str = "planner"
    """Who drives to each choice (a selector's ``selector.driver``): ``planner`` or
    ``guide``."""
    clearance: float = 0.3
    """The ``guide`` driver's path clearance beyond the robot's radius, m (a selector's
    ``selector.clearance``)."""
    far_utility: float = 0.0
    """The radius of the candidates' far utilities, m (a selector's
    ``selector.far_utility``; 0: not recorded)."""

    def __post_init__(self) -> None:
        if (self.candidates < 0 or self.interval < 1 or not self.spacing >= 0 or not self.clearance >= 0
                or not self.far_utility >= 0):
            raise AutosearchError("decisions needs candidates >= 0 (0: off), interval >= 1, spacing >= 0, "
                                  "clearance >= 0 and far_utility >= 0")
        if self.driver not in DRIVERS:
            raise AutosearchError(f"decisions.driver {self.driver!r}: use {' or '.join(DRIVERS)}")

    @property
    def enabled(self) -> bool:
        return self.candidates > 0


@dataclasses.dataclass(frozen=True)
class CollectConfig(RolloutConfig):
    """What a collection runs: ``episodes`` of the whole run (all shards together), on
    world j mod W for episode j; ``envs`` does not change the episodes."""

    envs: int = 16
    """Environments stepped together (does not change the episodes)."""
    dataset_id: str | None = None
    """'namespace/name-vN' (default: autosearch/<folder name>, with -v0 added if needed)."""
    description: str = ""
    """Human description (default: one written from the settings)."""
    author: tuple[str, ...] = ()
    """Authors (Minari's ``author``, shown by ``minari list``)."""
    expert: str | None = None
    """A method asked at every step while ``method`` drives, its actions stored as
    ``infos/expert_action`` (DAgger labels: e.g. ``camera-frontier`` labelling the
    states a trained policy visits); built with the run's alpha range and planner
    settings. None: no labels."""
    guide: GuideConfig = dataclasses.field(default_factory=GuideConfig)
    """A frontier guide run beside the method (``toolkit.frontier.guide``, the one of
    ``TrainConfig.guide``), its values at every observation stored as ``infos/guide``
    for the warm start of a guided policy (the settings must equal the training's).
    Off by default."""
    decisions: DecisionRecording = dataclasses.field(default_factory=DecisionRecording)
    """Record decisions instead of steps (off by default)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.decisions.enabled:
            self._check_decisions()
        self.shard_range(self.episodes)  # refuses more shards than episodes
        if self.dataset_id is not None:
            schema.parse_dataset_id(self.dataset_id)
        if self.guide.enabled and self.sim.discrete_actions:
            raise AutosearchError("--guide needs continuous actions (a guided policy drives (v, w)): leave it out")
        if self.expert is not None:
            expert = get_method(self.expert)
            if expert.needs_checkpoint:
                raise AutosearchError(f"--expert {self.expert!r} needs a checkpoint of its own: use a planner "
                                      f"({', '.join(m for m in method_names() if not get_method(m).needs_checkpoint)})")

    def _check_decisions(self) -> None:
        if self.method not in DECISION_METHODS:
            raise AutosearchError(f"--decisions records the decisions of {', '.join(DECISION_METHODS)}, not "
                                  f"{self.method!r}: choose one of them, or leave --decisions out")
        if self.expert is not None or self.guide.enabled:
            raise AutosearchError("--decisions records the planner's own choice at each decision: leave --expert and "
                                  "--guide out")
        lo, hi = self.alpha_range
        if self.method != "ppo-frontier" and lo != hi:
            raise AutosearchError(f"--decisions records a planner at one alpha (its choices are the clone's target), "
                                  f"not alpha ~ U({lo:g}, {hi:g}): give --alpha A (a selector's selector.alpha)")

    @property
    def uses_alpha(self) -> bool:
        """The method or its expert takes an alpha."""
        return any(get_method(m).uses_alpha for m in (self.method, self.expert) if m)

    def expert_config(self) -> CollectConfig:
        """The expert's run settings: this run's, with its method (so a ``guide-follower``
        expert follows the run's guide)."""
        return dataclasses.replace(self, method=self.expert, checkpoint=None, expert=None)

    @property
    def episode_range(self) -> range:
        """The run's episode indices this shard collects."""
        return self.shard_range(self.episodes)


def build_collect_config(method: str, protocol: str | os.PathLike | None = None,
                         overrides: dict[str, Any] | None = None,
                         sim_overrides: dict[str, Any] | None = None,
                         sets: dict[str, Any] | None = None) -> CollectConfig:
    """A CollectConfig from an evaluation protocol file (``data/configs/*.yaml``: its
    worlds, seed, envs, sim and frontier settings and the method's alpha range),
    ``sets`` (``--set``) and command-line overrides (None values ignored).
    ``episodes`` there counts per world, as in an evaluation: the run collects that
    many times the number of its worlds (episode j on world j mod W)."""
    overrides = dict(overrides or {})
    guide = overrides.pop("guide", None)
    decisions = overrides.pop("decisions", None)
    settings = resolve_settings(method, protocol, overrides, sim_overrides, sets)
    where = str(protocol) if protocol else "settings"
    if guide is not None:  # --guide METHOD keeps the protocol's other guide settings
        base = settings.get("guide") or {}
        if not isinstance(base, dict):
            raise AutosearchError(f"{where}: 'guide' must be a mapping of guide settings (e.g. --set guide.clearance=0.3)")
        settings["guide"] = {**base, "method": guide}
    if decisions is not None:  # --decisions K keeps the protocol's other decision settings
        if not isinstance(decisions, int) or decisions < 1:
            raise AutosearchError(f"--decisions {decisions!r}: give the most candidates a decision shows, 1 or more "
                                  "(leave it out to record steps)")
        base = settings.get("decisions") or {}
        if not isinstance(base, dict):
            raise AutosearchError(f"{where}: 'decisions' must be a mapping of decision settings (e.g. --set "
                                  "decisions.interval=10)")
        settings["decisions"] = {**base, "candidates": decisions}
    if "episodes" in settings:
        per_world = convert(settings["episodes"], int, f"{where}.episodes")
        names = convert(settings.get("world_names") or (), tuple[str, ...], f"{where}.world_names")
        split = convert(settings.get("split") or "", str, f"{where}.split")
        index = WorldBank.index(convert(settings.get("worlds", CollectConfig.worlds), str, f"{where}.worlds"))
        count = len(names) if names else sum(1 for e in index if not split or e.get("split", "") == split)
        settings["episodes"] = per_world * count
    return build_config(CollectConfig, method, settings, where=where)


def check_collect_memory(cfg: CollectConfig) -> None:
    """Refuse a collection whose per-env episode buffers cannot fit in memory."""
    sim = cfg.sim
    envs = min(cfg.envs, len(cfg.episode_range))
    if cfg.decisions.enabled:
        from toolkit.frontier.decision import candidate_features

        d = cfg.decisions
        row = 4 * d.candidates * (len(candidate_features(d.far_utility)) + 1) + 64  # candidates, mask, the rest
        rows = -(-sim.max_steps // d.interval) + 1
        check_fits(envs * rows * row * 2, f"recording {envs} episodes of {rows:,} decisions at once",
                   "use fewer --envs or fewer --decisions")
        return
    crops = 2 * len(sim.crop_scales) * sim.crop_size**2  # map and searched codes, uint8
    row = (4 * sim.lidar_beams + crops + 12 + 28 + 8 + 4 + 2 + (8 if cfg.expert else 0)
           + 4 * cfg.guide.dim)  # observations, infos, action, reward, flags, the expert's label, the guide
    check_fits(envs * (sim.max_steps + 1) * row * 2, f"recording {envs} episodes of {sim.max_steps:,} steps at once",
               "use fewer --envs or shorter episodes (--max-steps)")
