"""The method registry: every search method by name, and how to build its policy.

A method is built by a function ``build(sim, cfg) -> Policy`` (the ``toolkit.policy``
protocol) named as ``"module:function"``, imported only when the method is built: so
listing methods (``autosearch --help``, error messages) imports neither the planners'
kernels nor torch. Users add their own with :func:`register`.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import TYPE_CHECKING, Any

from toolkit.errors import AutosearchError

if TYPE_CHECKING:
    from toolkit.policy import Policy
    from toolkit.sim.batch import BatchSim


@dataclasses.dataclass(frozen=True)
class Method:
    """One search method."""

    name: str
    """Name on the command line and in run folders (e.g. ``camera-frontier``)."""
    summary: str
    """One line for help texts."""
    builder: str
    """``"module:function"``: ``function(sim, cfg)`` returns the policy, where ``cfg`` is
    the run's ``RolloutConfig`` (method, alpha range, planner settings, checkpoint)."""
    uses_alpha: bool = False
    """Takes an alpha (the frontier methods' cost weight)."""
    needs_checkpoint: bool = False
    """Needs ``--checkpoint`` (a trained policy)."""
    paper_alpha: tuple[float, float] | None = None
    """The paper's alpha range for this method, where it gave one."""
    sim_defaults: str | None = None
    """``"module:function"``: ``function(checkpoint)`` gives simulator settings a run of
    this method starts from (a trained policy's sensors and crops)."""
    checker: str | None = None
    """``"module:function"``: ``function(cfg)`` refuses a RolloutConfig the method cannot
    run (checked when the config is built, before any work)."""

    def build(self, sim: BatchSim, cfg: Any) -> Policy:
        return _resolve(self.builder)(sim, cfg)

    def check(self, cfg: Any) -> None:
        if self.checker is not None:
            _resolve(self.checker)(cfg)

    def default_sim(self, checkpoint: str | None) -> dict[str, Any]:
        """Simulator settings of ``sim_defaults`` for ``checkpoint`` ({} without)."""
        if self.sim_defaults is None or checkpoint is None:
            return {}
        return _resolve(self.sim_defaults)(checkpoint)


def _resolve(name: str):
    module, _, attr = name.partition(":")
    return getattr(importlib.import_module(module), attr)


_REGISTRY: dict[str, Method] = {}


def register(method: Method) -> Method:
    """Add ``method`` (its name must be new); return it."""
    if method.name in _REGISTRY:
        raise ValueError(f"method {method.name!r} is already registered")
    _REGISTRY[method.name] = method
    return method


def method_names() -> list[str]:
    """Registered method names, in registration order."""
    return list(_REGISTRY)


def get_method(name: str) -> Method:
    """The method called ``name``, or one line naming the known ones."""
    if name not in _REGISTRY:
        raise AutosearchError(f"unknown method {name!r}: use one of {', '.join(_REGISTRY)}")
    return _REGISTRY[name]


def build_policy(sim: BatchSim, cfg: Any) -> Policy:
    """The policy of ``cfg.method`` for ``sim``."""
    return get_method(cfg.method).build(sim, cfg)


_FRONTIER = "toolkit.frontier.policy:build"
register(Method("camera-frontier", "Camera Frontier Exploration (the paper's CFE): goals on the edge of the "
                "camera-searched area", _FRONTIER, uses_alpha=True, paper_alpha=(0.25, 0.75)))
register(Method("map-frontier", "Map Frontier Exploration (MFE, the paper's baseline): goals on the edge of the "
                "LiDAR map", _FRONTIER, uses_alpha=True, paper_alpha=(0.0, 1.0)))
register(Method("oracle-camera-frontier", "camera frontier planning paths on the ground-truth map", _FRONTIER,
                uses_alpha=True, paper_alpha=(0.25, 0.75)))
register(Method("oracle-map-frontier", "map frontier planning paths on the ground-truth map", _FRONTIER,
                uses_alpha=True, paper_alpha=(0.0, 1.0)))
register(Method("random", "uniform random actions", "toolkit.policy:build_random"))
register(Method("guide-follower", "follows the frontier guide a guided policy sees (camera frontier, alpha 0.5, 1 m "
                "ahead; collect --guide's when given) behind the LiDAR safety stop: what the guide's values are worth",
                "toolkit.frontier.follower:build",
                checker="toolkit.frontier.follower:check"))
_TRAINED = {"needs_checkpoint": True, "sim_defaults": "toolkit.rl.checkpoint:sim_settings",
            "checker": "toolkit.rl.method:check_config"}
register(Method("ppo", "a policy trained by 'autosearch train' (PPO, rsl-rl), its distribution's mode",
                "toolkit.rl.method:build", **_TRAINED))
register(Method("ppo-safe", "the trained policy behind a LiDAR safety stop (speed capped so the robot cannot "
                "reach what its last scan saw)", "toolkit.rl.method:build_safe", **_TRAINED))
register(Method("ppo-fallback", "the trained policy, camera frontier exploration (its alpha) driving while the policy's "
                "search stalls (settings: fallback)", "toolkit.rl.fallback:build", uses_alpha=True, **_TRAINED))
