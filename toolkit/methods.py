"""The method registry: every search method by name, and how to build its policy.

A method is built by a function ``build(sim, cfg) -> Policy`` (the ``toolkit.policy``
protocol) named as ``"module:function"``, imported only when the method is built: so
listing methods (``autosearch --help``, error messages) imports neither the planners'
kernels nor torch.

Methods of your own (see docs/methods.md) come from:

- :func:`register` in your code, e.g. a module imported by ``--plugin MODULE`` (a module
  name or a ``.py`` file) on ``eval``, ``view`` and ``collect``;
- a package's entry point in the group ``autosearch.methods`` (its object a ``Method``,
  a list of them, or a module that registers its methods when imported), loaded the
  first time a name is not among the registered ones.

Run folders and datasets record where a method's code came from (``method_source``).
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import re
import sys
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

from toolkit.errors import AutosearchError
from toolkit.provenance import file_sha256

if TYPE_CHECKING:
    from toolkit.policy import Policy
    from toolkit.sim.batch import BatchSim

#: Entry-point group of methods from other packages.
ENTRY_POINT_GROUP = "autosearch.methods"
#: What a method name may be: it is typed on command lines and stored in files.
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
_TARGET = re.compile(r"[A-Za-z_][\w.]*:[A-Za-z_]\w*")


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
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise AutosearchError(f"cannot load {name!r} ({type(exc).__name__}: {exc}): check the method's module") from None


_REGISTRY: dict[str, Method] = {}
#: Where each method not built into the toolkit came from (its plugin or entry point).
_ORIGIN: dict[str, str] = {}
_entry_points_loaded = False
_entry_point_errors: list[str] = []


def _check_method(method: Any) -> None:
    if not isinstance(method, Method):
        raise AutosearchError(f"register() takes a toolkit.methods.Method, got {type(method).__name__}")
    if not isinstance(method.name, str) or not NAME.fullmatch(method.name):
        raise AutosearchError(f"method name {method.name!r}: use 1 to 64 letters, digits, '-', '_' or '.', beginning "
                              "with a letter or digit")
    if not isinstance(method.summary, str) or not method.summary.isprintable():
        raise AutosearchError(f"method {method.name!r}: its summary must be one printable line")
    for field in ("builder", "sim_defaults", "checker"):
        value = getattr(method, field)
        if (value is not None or field == "builder") and not (isinstance(value, str) and _TARGET.fullmatch(value)):
            raise AutosearchError(f"method {method.name!r}: {field} {value!r} must name a function as "
                                  "'module:function'")


def register(method: Method) -> Method:
    """Add ``method`` (its name must be new); return it."""
    _check_method(method)
    if method.name in _REGISTRY:
        raise AutosearchError(f"method {method.name!r} is already registered: choose another name")
    _REGISTRY[method.name] = method
    return method


def method_names() -> list[str]:
    """Registered method names, in registration order."""
    return list(_REGISTRY)


def get_method(name: str) -> Method:
    """The method called ``name`` (looked for among the entry points of other packages
    if it is not registered yet), or one line naming the known ones."""
    if name not in _REGISTRY:
        load_entry_points()
    if name not in _REGISTRY:
        broken = f"; entry points that failed to load: {'; '.join(_entry_point_errors)}" if _entry_point_errors else ""
        raise AutosearchError(f"unknown method {name!r}: use one of {', '.join(_REGISTRY)}, or load yours with "
                              f"--plugin MODULE{broken}")
    return _REGISTRY[name]


def build_policy(sim: BatchSim, cfg: Any) -> Policy:
    """The policy of ``cfg.method`` for ``sim``; a config that asks for an expert's
    labels (``cfg.expert``, a method name) or a frontier guide's values (``cfg.guide``
    enabled), as a collection's does, gets the method wrapped to record them: the
    guide outermost (``GuidedPolicy``), then the expert (``Labelled``). A config that
    records decisions (``cfg.decisions`` enabled) gets the method as a decision source
    (``toolkit.rl.selector_method.build_decisions``)."""
    decisions = getattr(cfg, "decisions", None)
    if decisions is not None and decisions.enabled:
        get_method(cfg.method)
        return _resolve("toolkit.rl.selector_method:build_decisions")(sim, cfg)
    policy = get_method(cfg.method).build(sim, cfg)
    expert = getattr(cfg, "expert", None)
    if expert is not None:
        from toolkit.policy import Labelled

        policy = Labelled(policy, get_method(expert).build(sim, cfg.expert_config()), sim.num_envs)
    guide = getattr(cfg, "guide", None)
    if guide is not None and guide.enabled:  # the training's planner settings: the values a guided policy sees
        from toolkit.frontier.guide import FrontierGuide, GuidedPolicy

        policy = GuidedPolicy(policy, FrontierGuide(sim, guide))
    return policy


def _registered_since(before: set[str], origin: str) -> list[str]:
    new = [n for n in _REGISTRY if n not in before]
    for n in new:
        _ORIGIN[n] = origin
    return new


def load_plugin(spec: str) -> list[str]:
    """Import ``spec`` (a module name, or a ``.py`` file) for the methods it registers;
    return their names. A module already imported is not imported again."""
    before = set(_REGISTRY)
    path = Path(spec)
    if spec.endswith(".py") or path.is_file():
        if not path.is_file():
            raise AutosearchError(f"--plugin {spec!r}: no such file: give a .py file or a module name")
        name = f"autosearch_plugin_{path.stem}_{file_sha256(path)[:12]}"
        if name not in sys.modules:
            loader = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(loader)
            sys.modules[name] = module
            try:
                loader.loader.exec_module(module)
            except AutosearchError:
                del sys.modules[name]
                raise
            except Exception as exc:
                del sys.modules[name]
                raise AutosearchError(f"--plugin {spec!r} failed to import ({type(exc).__name__}: {exc}): fix the "
                                      "module") from None
    else:
        try:
            importlib.import_module(spec)
        except AutosearchError:
            raise
        except Exception as exc:
            raise AutosearchError(f"--plugin {spec!r} failed to import ({type(exc).__name__}: {exc}): give an "
                                  "importable module name or a .py file") from None
    return _registered_since(before, f"--plugin {spec}")


def load_plugins(specs) -> list[str]:
    """``load_plugin`` of each of ``specs`` (None: none)."""
    return [name for spec in specs or () for name in load_plugin(spec)]


def load_entry_points() -> None:
    """Load the methods of every installed package's ``autosearch.methods`` entry
    point (once); an entry point that fails is remembered, and named when a method is
    not found."""
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        before = set(_REGISTRY)
        try:
            obj = ep.load()
            for m in obj if isinstance(obj, (list, tuple)) else [obj]:
                if isinstance(m, Method) and m.name not in _REGISTRY:
                    register(m)
        except Exception as exc:
            _entry_point_errors.append(f"{ep.name} = {ep.value} ({type(exc).__name__}: {exc})")
            continue
        _registered_since(before, f"entry point {ep.name} = {ep.value}")


def method_source(name: str) -> dict[str, Any]:
    """Where the code of method ``name`` comes from, for manifests: its builder and,
    for a method not built into the toolkit, how it was loaded and its module's file
    and SHA-256 (the toolkit's own code is named by the run's git commit)."""
    m = get_method(name)
    out: dict[str, Any] = {"name": name, "builder": m.builder}
    module_name = m.builder.partition(":")[0]
    if module_name.split(".")[0] == "toolkit":
        out["builtin"] = True
        return out
    out["builtin"] = False
    out["loaded_by"] = _ORIGIN.get(name, "register() in the caller's code")
    module = sys.modules.get(module_name)
    file = getattr(module, "__file__", None)
    if file:
        out["file"] = str(Path(file).resolve())
        out["sha256"] = file_sha256(file)
    return out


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
                "ahead; collect --guide's when given) behind the LiDAR safety stop and its way through narrow doorways: "
                "what the guide's values are worth",
                "toolkit.frontier.follower:build",
                checker="toolkit.frontier.follower:check"))
_TRAINED = {"needs_checkpoint": True, "sim_defaults": "toolkit.rl.checkpoint:sim_settings",
            "checker": "toolkit.rl.method:check_config"}
register(Method("ppo", "a policy trained by 'autosearch train' (PPO, rsl-rl), its distribution's mode",
                "toolkit.rl.method:build", **_TRAINED))
register(Method("ppo-frontier", "a learned frontier selector ('autosearch train' with a selector): it chooses camera "
                "or map frontier's next waypoint among the planner's candidates, the planner drives",
                "toolkit.rl.selector_method:build", needs_checkpoint=True,
                sim_defaults="toolkit.rl.checkpoint:sim_settings", checker="toolkit.rl.selector_method:check_config"))
register(Method("ppo-safe", "the trained policy behind a LiDAR safety stop (speed capped so the robot cannot "
                "reach what its last scan saw)", "toolkit.rl.method:build_safe", **_TRAINED))
register(Method("ppo-fallback", "the trained policy, camera frontier exploration (its alpha) driving while the policy's "
                "search stalls (settings: fallback)", "toolkit.rl.fallback:build", uses_alpha=True, **_TRAINED))
