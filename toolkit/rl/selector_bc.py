"""The warm start of a learned frontier selector: the planner's own choices cloned
before PPO, online (``warm_start.expert_decisions``) or from decision datasets
(``warm_start.dataset``, ``collect --decisions``).

Online, the trainer's decision env runs ``decisions`` steps with every env taking the
planner's own choice (``DecisionVecEnv.expert``), so the states are the planner's. From
a dataset, every recorded decision is a state and its ``planner_choice`` the target (a
dataset of the selector's planner, its alpha, candidates, interval, spacing, features,
planner settings and sensors: ``check_datasets``). Either way the actor learns the
targets by cross-entropy over the masked candidates (with a share ``smoothing`` of the
target spread over every real candidate, so that the clone is not certain and PPO
still tries the others), the critic (if asked) the decisions' discounted returns (PPO's
discount per decision, the rewards times ``reward_scale``; episodes cut by the time
limit are not bootstrapped). With observation normalisation the statistics are set
from these states first. The report gives the clone's agreement with the planner on
the states it learned from.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from tensordict import TensorDict

from toolkit.dataset import schema
from toolkit.dataset.reader import RolloutReader
from toolkit.errors import AutosearchError
from toolkit.frontier.config import FrontierConfig
from toolkit.rl.distributions import MaskedCategoricalDistribution
from toolkit.rl.bc import discounted_returns
from toolkit.rl.decisions import privileged_features
from toolkit.rl.selector_config import (CANDIDATES, DECISION, DECISION_FEATURES, MASK, PRIVILEGED, SELECTOR_SPEC,
                                        SelectorConfig, candidate_features)
from toolkit.settings import to_plain
from toolkit.sim import observation


@dataclasses.dataclass
class CloneResult:
    transitions: int
    """Decisions recorded (steps x envs)."""
    agreement: float
    """Share of them where the clone's most likely candidate is the planner's choice."""
    actor_loss: list[float]
    """Mean cross-entropy per epoch."""
    seconds: float
    batch_actor_loss: list[float] = dataclasses.field(default_factory=list)


def smoothed_cross_entropy(logits: torch.Tensor, mask: torch.Tensor, target: torch.Tensor,
                           smoothing: float) -> torch.Tensor:
    """Mean cross-entropy of masked ``logits`` [B, K] to ``target`` [B] with the share
    ``smoothing`` of each target spread evenly over the row's real candidates (``mask``)."""
    logp = torch.log_softmax(logits, dim=-1)
    real = (mask > 0.5).float()
    want = (1.0 - smoothing) * F.one_hot(target, logits.shape[-1]).float() + smoothing * real / real.sum(-1, True)
    return -(want * logp.masked_fill(real == 0, 0.0)).sum(-1).mean()


def clone_planner(trainer, decisions: int, epochs: int, batch_size: int, learning_rate: float, critic: bool,
                  seed: int, smoothing: float = 0.0) -> CloneResult:
    """Clone the planner of ``trainer``'s ``DecisionVecEnv`` into its actor, online over
    ``decisions`` steps of every env (module doc)."""
    t0 = time.perf_counter()
    env = trainer.env
    obs_steps, experts, rewards, dones = [], [], [], []
    with torch.inference_mode():
        for _ in range(decisions):
            obs = env.get_observations()
            obs_steps.append(obs.clone())
            expert = torch.from_numpy(env.expert.copy())
            experts.append(expert)
            _, r, d, _ = env.step(expert.float().unsqueeze(-1))
            rewards.append(r.clone())
            dones.append(d.clone().bool())
            trainer.env_steps += env.num_envs * env.sim_steps_per_step
            env.finished = []
    gamma = trainer.rl_cfg["algorithm"]["gamma"]
    returns = torch.zeros(decisions, env.num_envs)
    acc = torch.zeros(env.num_envs)
    for s in range(decisions - 1, -1, -1):  # the last steps' returns stop at the recording's end
        acc = rewards[s] + gamma * acc * (~dones[s]).float()
        returns[s] = acc
    result = fit_clone(trainer, torch.cat(obs_steps), torch.cat(experts), returns.reshape(-1), epochs, batch_size,
                       learning_rate, critic, seed, smoothing)
    result.seconds = time.perf_counter() - t0
    return result


def check_datasets(datasets: Sequence[str | os.PathLike], selector: SelectorConfig, sim_config) -> None:
    """Refuse warm-start datasets that are not decisions of ``selector``'s planner as it
    trains (metadata only; ``train`` checks them before any work)."""
    want = {"method": selector.method, "alpha": selector.alpha, "candidates": selector.candidates,
            "interval": selector.interval, "spacing": selector.spacing, "driver": selector.driver,
            "clearance": selector.clearance, "far_utility": selector.far_utility,
            "candidate_features": list(candidate_features(selector.far_utility)),
            "decision_features": list(DECISION_FEATURES)}
    planner = to_plain(FrontierConfig())
    for dataset in datasets:
        with RolloutReader(dataset) as reader:
            meta = reader.metadata
        have = schema.decision_settings(meta.get("decisions"))
        if not isinstance(have, dict):
            raise AutosearchError(f"warm-start dataset {str(dataset)!r} holds steps, not decisions: collect the "
                                  f"selector's with 'autosearch collect --method {selector.method} --alpha "
                                  f"{selector.alpha:g} --decisions {selector.candidates}'")
        diff = [f"{k} {have.get(k)!r} (dataset) vs {v!r}" for k, v in want.items() if have.get(k) != v]
        frontier = (meta.get("policy") or {}).get("frontier")
        if frontier is not None and {**planner, **frontier} != planner:
            diff.append("the planner's settings (metadata policy.frontier) differ from the defaults a selector "
                        "trains with")
        diff += observation.spec_mismatch(meta.get("sim_config") or {}, sim_config, fields=SELECTOR_SPEC)
        if diff:
            raise AutosearchError(f"warm-start dataset {str(dataset)!r} is not the selector's decisions ({diff[0]}): "
                                  "collect it with the training's selector settings and sensors")


def load_decisions(datasets: Sequence[str | os.PathLike], gamma: float, reward_scale: float,
                   privileged: bool = False):
    """Every decision of ``datasets`` (observations, the planner's choices, discounted
    returns), as tensors for ``fit_clone``; with ``privileged``, a privileged critic's
    features too, from the worlds' reachable areas and the infos' searched m²."""
    groups = {CANDIDATES: [], MASK: [], DECISION: []}
    priv = []
    targets, returns = [], []
    for dataset in datasets:
        with RolloutReader(dataset) as reader:
            reach = np.array([float(w["reachable_area_m2"]) for w in reader.metadata["worlds"]])
            for ep in reader.episodes():
                n = len(ep)
                for key in groups:
                    groups[key].append(ep.observations[key][:n])
                if privileged:
                    priv.append(privileged_features(reach[ep.infos["world"][:n]], ep.infos["searched_m2"][:n]))
                targets.append(ep.infos["planner_choice"][:n])
                returns.append(discounted_returns(ep.rewards.astype(np.float64) * reward_scale, gamma))
    if privileged:
        groups[PRIVILEGED] = priv
    obs = TensorDict({k: torch.from_numpy(np.concatenate(v)) for k, v in groups.items()},
                     batch_size=[sum(len(t) for t in targets)])
    return obs, torch.from_numpy(np.concatenate(targets)), torch.from_numpy(np.concatenate(returns)).float()


def clone_datasets(trainer, datasets: Sequence[str | os.PathLike], epochs: int, batch_size: int,
                   learning_rate: float, critic: bool, seed: int, smoothing: float, reward_scale: float) -> CloneResult:
    """Clone the planner's choices recorded in decision ``datasets`` into ``trainer``'s
    actor (module doc)."""
    t0 = time.perf_counter()
    obs, targets, returns = load_decisions(datasets, trainer.rl_cfg["algorithm"]["gamma"], reward_scale,
                                           trainer.cfg.selector.privileged_critic)
    result = fit_clone(trainer, obs, targets, returns, epochs, batch_size, learning_rate, critic, seed, smoothing)
    result.seconds = time.perf_counter() - t0
    return result


def fit_clone(trainer, obs_all: TensorDict, expert_all: torch.Tensor, ret_all: torch.Tensor, epochs: int,
              batch_size: int, learning_rate: float, critic: bool, seed: int, smoothing: float) -> CloneResult:
    """Fit ``trainer``'s actor (and critic) to the decisions ``obs_all``, their targets
    and returns (module doc)."""
    t0 = time.perf_counter()
    actor, value = trainer.alg.actor, trainer.alg.critic
    if getattr(actor, "obs_normalization", False):
        actor.update_normalization(obs_all)
        if critic:
            value.update_normalization(obs_all)
    params = list(actor.parameters()) + (list(value.parameters()) if critic else [])
    opt = torch.optim.Adam(params, lr=learning_rate)
    gen = torch.Generator().manual_seed(seed)
    total = len(expert_all)
    losses, batch_losses = [], []
    for _ in range(epochs):
        order = torch.randperm(total, generator=gen)
        epoch_loss = []
        for b in range(0, total, batch_size):
            idx = order[b:b + batch_size]
            ob = obs_all[idx]
            logits = MaskedCategoricalDistribution.masked_logits(actor.scores(ob))
            loss = smoothed_cross_entropy(logits, ob[MASK], expert_all[idx], smoothing)
            if critic:
                loss_v = F.mse_loss(value(ob).squeeze(-1), ret_all[idx])
                total_loss = loss + loss_v
            else:
                total_loss = loss
            opt.zero_grad()
            total_loss.backward()
            torch.nn.utils.clip_grad_norm_(params, 1.0)
            opt.step()
            epoch_loss.append(float(loss.detach()))
            batch_losses.append(epoch_loss[-1])
        losses.append(float(np.mean(epoch_loss)))
    with torch.no_grad():
        hits = 0
        for b in range(0, total, 4096):
            logits = MaskedCategoricalDistribution.masked_logits(actor.scores(obs_all[b:b + 4096]))
            hits += int((logits.argmax(-1) == expert_all[b:b + 4096]).sum())
    return CloneResult(total, hits / max(total, 1), losses, time.perf_counter() - t0, batch_losses)
