"""The learned policy as the ``ppo`` method: ``eval``, ``view`` and ``collect`` run it
through the rollout driver like any planner.

The checkpoint's simulator settings become the run's defaults (the registry's
``sim_defaults``); settings that change the observations or actions (beams, ranges,
crops, speed limits, episode length) must equal the checkpoint's, or the run is refused
naming them. Actions are the distribution's mode (deterministic) unless
``stochastic``. A recurrent policy's memory is emptied when its env begins an episode.
A policy trained with a frontier guide (``TrainConfig.guide``) gets it here too, built
from the checkpoint's settings, and ``view`` draws the guide's path.
``ppo-safe`` puts the policy behind the LiDAR safety stop (``toolkit.sim.safety``), whose
steps here also keep off what the robot's map holds, and a guided policy's with its
guide's way through narrow doorways (``toolkit.frontier.passage``); a policy trained
behind it keeps it under ``ppo`` too.
"""

from __future__ import annotations

import numpy as np
import torch
from rsl_rl.utils import resolve_class

from toolkit.errors import AutosearchError
from toolkit.frontier.guide import FrontierGuide, GuideConfig, saved_guide
from toolkit.frontier.passage import safety_stop
from toolkit.policy import BasePolicy
from toolkit.rl.checkpoint import load_checkpoint, load_state
from toolkit.rl.env import GroupWriter, observation_buffer, policy_to_sim
from toolkit.rl.selector_config import checkpoint_selector
from toolkit.settings import from_mapping
from toolkit.sim.batch import BatchSim
from toolkit.sim.observation import SPEC_FIELDS, spec_mismatch


def build_actor(ckpt: dict, obs, num_actions: int) -> torch.nn.Module:
    """The checkpoint's actor (weights loaded), for observation groups shaped like ``obs``."""
    actor_cfg = dict(ckpt["rsl_rl"]["actor"])
    cls, kwargs = resolve_class(actor_cfg)
    actor = cls(obs, ckpt["rsl_rl"]["obs_groups"], "actor", num_actions, **kwargs)
    load_state(actor, ckpt["actor_state_dict"], "actor", ckpt["path"])
    actor.eval()
    return actor


def checkpoint_guide(ckpt: dict) -> GuideConfig:
    """The frontier guide a checkpoint's policy was trained with (none before guides existed)."""
    return from_mapping(GuideConfig, saved_guide(ckpt["config"].get("guide")), "guide")


class PPOPolicy(BasePolicy):
    """A trained actor driving ``sim``.

    Args:
        sim: the simulator (its settings must match the checkpoint's in
            ``toolkit.sim.observation.SPEC_FIELDS``).
        checkpoint: a file written by ``autosearch train`` (or its run folder).
        stochastic: sample actions instead of taking the mode.
    """

    def __init__(self, sim: BatchSim, checkpoint: str, stochastic: bool = False, safety: bool = False):
        ckpt = load_checkpoint(checkpoint)
        check_spec(ckpt, sim.config)
        self.sim_config = sim.config
        self.stochastic = stochastic
        guide = checkpoint_guide(ckpt)
        self.guide = FrontierGuide(sim, guide) if guide.enabled else None
        continuous = not sim.config.discrete_actions
        self.safety = safety_stop(sim, self.guide, map_check=True) if safety and continuous else None
        self._obs = observation_buffer(sim.config, sim.num_envs, guide_dim=guide.dim)
        self._write = GroupWriter(self._obs)
        self.actor = build_actor(ckpt, self._obs, 1 if sim.config.discrete_actions else 2)
        self._out = np.zeros((sim.num_envs, 2))
        self._begun = torch.zeros(sim.num_envs, dtype=torch.bool)

    def begin_episodes(self, env_ids: np.ndarray, streams: np.ndarray) -> None:
        """A recurrent policy starts those envs' episodes with an empty memory (and
        the guide with fresh maps, the safety stop with no narrow stretch)."""
        if self.guide is not None:
            self.guide.begin_episodes(env_ids)
        if self.safety is not None:
            self.safety.begin_episodes(env_ids)
        if self.actor.is_recurrent:
            self._begun[:] = False
            self._begun[torch.as_tensor(env_ids, dtype=torch.long)] = True
            with torch.inference_mode():  # the state was made under it by act
                self.actor.reset(self._begun)

    def act(self, obs, sim: BatchSim) -> np.ndarray:
        self._write(obs, None if self.guide is None else self.guide.observe(sim))
        with torch.inference_mode():
            a = self.actor(self._obs, stochastic_output=self.stochastic)
        actions = policy_to_sim(a.numpy(), self.sim_config, self._out)
        return actions if self.safety is None else self.safety(obs["lidar"], actions)

    def overlays(self, env: int, sim: BatchSim):
        return [] if self.guide is None else self.guide.overlays(env, sim)


def check_spec(ckpt: dict, config, fields: tuple[str, ...] = SPEC_FIELDS) -> None:
    """Refuse simulator settings whose observations or actions differ from training
    (in ``fields``)."""
    diffs = spec_mismatch(ckpt["config"]["sim"], config, what="checkpoint", here="here", fields=fields)
    if diffs:
        raise AutosearchError(f"checkpoint {ckpt['path']!r} was trained with other simulator settings: "
                              f"{'; '.join(diffs)}; use the checkpoint's")


def check_config(cfg) -> None:
    """The method registry's check of a ``ppo`` run (before any work)."""
    ckpt = load_checkpoint(cfg.checkpoint_file)
    check_spec(ckpt, cfg.sim)
    if checkpoint_selector(ckpt).enabled:
        raise AutosearchError(f"checkpoint {ckpt['path']!r} is a frontier selector: use --method ppo-frontier")


def build(sim: BatchSim, cfg) -> PPOPolicy:
    """The ``ppo`` method (the method registry's builder)."""
    return PPOPolicy(sim, cfg.checkpoint_file, safety=trained_with_safety(cfg))


def build_safe(sim: BatchSim, cfg) -> PPOPolicy:
    """The ``ppo-safe`` method: the policy behind the LiDAR safety stop."""
    return PPOPolicy(sim, cfg.checkpoint_file, safety=True)


def trained_with_safety(cfg) -> bool:
    """A policy trained behind the safety stop keeps it (it is part of its world)."""
    return bool(load_checkpoint(cfg.checkpoint_file)["config"].get("safety_stop", False))
