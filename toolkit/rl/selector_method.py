"""A learned frontier selector as the ``ppo-frontier`` method: ``eval``, ``view`` and
``collect`` run it through the rollout driver like any planner.

Every ``selector.interval`` steps of an episode (from its first) the checkpoint's actor
chooses the planner's next waypoint among its candidates (the most likely one); the
planner's path there is driven as ``selector.driver`` says (``toolkit.rl.decisions``).
Its simulator settings are the checkpoint's, as for ``ppo``, but for the crops, which
it never reads (``collect`` may record any);
``chosen`` and ``agreed`` count its decisions and how often its choice was the
planner's own; ``view`` draws the candidates by their probability.

Without a checkpoint the same policy takes the planner's own choice at every decision
(the planner on the decisions' clock): what ``collect --decisions`` records for camera
and map frontier (``build_decisions``). Each ``act`` leaves which envs decided
(``decided``) and what they chose (``picks``) for a decision recorder.
"""

from __future__ import annotations

import numpy as np
import torch

from toolkit.errors import AutosearchError
from toolkit.frontier.config import FrontierConfig
from toolkit.policy import BasePolicy
from toolkit.rl.checkpoint import load_checkpoint
from toolkit.rl.distributions import MaskedCategoricalDistribution
from toolkit.rl.decisions import SelectorDriver
from toolkit.rl.method import build_actor, check_spec
from toolkit.rl.selector_config import SELECTOR_SPEC, SelectorConfig, checkpoint_selector
from toolkit.sim.batch import BatchSim
from toolkit.sim.render import Overlay



class SelectorPolicy(BasePolicy):
    """A trained selector choosing a planner's waypoints in ``sim`` (``checkpoint``), or,
    without one, the planner of ``selector`` taking its own choices (with the planner
    settings ``frontier``; None: the defaults a selector trains with)."""

    def __init__(self, sim: BatchSim, checkpoint: str | None = None, selector: SelectorConfig | None = None,
                 frontier: FrontierConfig | None = None):
        n = sim.num_envs
        if checkpoint is None:
            if selector is None or not selector.enabled:
                raise ValueError("SelectorPolicy needs a checkpoint or a selector's planner")
            self.selector, self.actor = selector, None
            self.driver = SelectorDriver(sim, selector, frontier)
        else:
            ckpt = load_checkpoint(checkpoint)
            check_spec(ckpt, sim.config, SELECTOR_SPEC)
            self.selector = sel = checkpoint_selector(ckpt)
            if not sel.enabled:
                raise AutosearchError(f"checkpoint {ckpt['path']!r} is not a frontier selector: use --method ppo")
            self.driver = SelectorDriver(sim, sel)
            self.actor = build_actor(ckpt, self.driver.observe(sim, np.zeros(n, bool)), 1)
        self.decided = np.zeros(n, bool)
        """The envs that decided at the last ``act``."""
        self.picks = np.zeros(n, np.int64)
        """Each env's choice at its last decision."""
        self.chosen = np.zeros(n, np.int64)
        """Decisions with candidates this episode, per env."""
        self.agreed = np.zeros(n, np.int64)
        """Of them, those where the selector took the planner's own choice."""
        self._cells = np.full((n, self.selector.candidates), -1, np.int64)
        self._probs = np.zeros((n, self.selector.candidates), np.float32)

    def begin_episodes(self, env_ids: np.ndarray, streams: np.ndarray) -> None:
        self.driver.begin_episodes(env_ids)
        self.chosen[env_ids] = 0
        self.agreed[env_ids] = 0

    def act(self, obs, sim: BatchSim) -> np.ndarray:
        rows = sim.active & (sim.t % self.selector.interval == 0)
        self.decided[:] = rows
        if rows.any():
            td = self.driver.observe(sim, rows)
            last = self.driver.last
            if self.actor is None:
                picks = last.expert.copy()
                probs = np.where(np.arange(self.selector.candidates) == picks[:, None], 1.0, 0.0)
            else:
                with torch.inference_mode():
                    logits = MaskedCategoricalDistribution.masked_logits(self.actor.scores(td))
                    picks = logits.argmax(-1).numpy()
                    probs = logits.softmax(-1).numpy()
            self.picks[rows] = picks[rows]
            self._cells[rows] = last.cells[rows]
            self._probs[rows] = probs[rows]
            real = rows & (last.count > 0)
            self.chosen[real] += 1
            self.agreed[real] += picks[real] == last.expert[real]
            self.driver.choose(rows, picks)
        return self.driver.act(sim)

    def observe_final(self, sim: BatchSim, rows: np.ndarray) -> None:
        """Lay open the decision of the envs of ``rows`` (bool (N,)) at their current state
        without taking it (``driver.last``): an episode's final observation."""
        self.driver.observe(sim, rows)

    def episode_info(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        """The planner's figures, and the share of the selector's decisions that took
        the planner's own choice (``agreement``)."""
        info = self.driver.planner.episode_info(env_ids)
        chosen = self.chosen[env_ids]
        info["agreement"] = np.where(chosen > 0, self.agreed[env_ids] / np.maximum(chosen, 1), np.nan)
        return info

    def overlays(self, env: int, sim: BatchSim):
        """The last decision's candidates, coloured by the selector's probability (grey
        under 5 %, yellow to 30 %, red above), then the planner's path and waypoint (the
        chosen candidate, while it is the waypoint)."""
        w = sim.world[env]
        cols, res, (ox, oy) = int(sim.store.cols[w]), float(sim.store.res[w]), sim.store.origin[w]
        cells, probs = self._cells[env], self._probs[env]
        real = cells >= 0
        xy = np.stack([ox + (cells % cols + 0.5) * res, oy + (cells // cols + 0.5) * res], 1)
        bands = [(probs < 0.05, (150, 150, 150)), ((probs >= 0.05) & (probs < 0.3), (230, 200, 0)),
                 (probs >= 0.3, (220, 30, 30))]
        marks = [Overlay(xy[real & band], colour, True) for band, colour in bands if (real & band).any()]
        return marks + self.driver.planner.overlays(env, sim)


def check_config(cfg) -> None:
    """The method registry's check of a ``ppo-frontier`` run (before any work)."""
    ckpt = load_checkpoint(cfg.checkpoint_file)
    check_spec(ckpt, cfg.sim, SELECTOR_SPEC)
    if not checkpoint_selector(ckpt).enabled:
        raise AutosearchError(f"checkpoint {ckpt['path']!r} is not a frontier selector: use --method ppo")


def build(sim: BatchSim, cfg) -> SelectorPolicy:
    """The ``ppo-frontier`` method (the method registry's builder)."""
    return SelectorPolicy(sim, cfg.checkpoint_file)


def build_decisions(sim: BatchSim, cfg) -> SelectorPolicy:
    """The policy of a collection of decisions (``cfg.decisions``): a learned selector
    whose decisions are the ones asked for, or the planner of ``cfg.method`` at its one
    alpha taking its own choices."""
    d = cfg.decisions
    if cfg.method == "ppo-frontier":
        policy = SelectorPolicy(sim, cfg.checkpoint_file)
        sel = policy.selector
        if ((sel.candidates, sel.interval, sel.spacing, sel.driver, sel.clearance, sel.far_utility)
                != (d.candidates, d.interval, d.spacing, d.driver, d.clearance, d.far_utility)):
            raise AutosearchError(f"checkpoint {cfg.checkpoint_file!r} decides among {sel.candidates} candidates every "
                                  f"{sel.interval} steps (spacing {sel.spacing:g} m, driver {sel.driver}, clearance "
                                  f"{sel.clearance:g} m, far utility {sel.far_utility:g} m), not {d.candidates} every "
                                  f"{d.interval} ({d.spacing:g} m, driver {d.driver}, {d.clearance:g} m, "
                                  f"{d.far_utility:g} m): use --decisions {sel.candidates} and its decisions.interval, "
                                  "decisions.spacing, decisions.driver, decisions.clearance and decisions.far_utility")
        return policy
    selector = SelectorConfig(method=cfg.method, alpha=float(cfg.alpha_range[0]), candidates=d.candidates,
                              spacing=d.spacing, interval=d.interval, driver=d.driver, clearance=d.clearance,
                              far_utility=d.far_utility)
    return SelectorPolicy(sim, selector=selector, frontier=cfg.frontier)
