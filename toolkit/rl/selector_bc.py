"""The warm start of a learned frontier selector: the planner's own choices cloned
online, before PPO (``warm_start.expert_decisions``).

The trainer's decision env runs ``decisions`` steps with every env taking the planner's
own choice (``DecisionVecEnv.expert``), so the states are the planner's; the actor
learns them by cross-entropy to that choice over the masked candidates (with a share
``smoothing`` of the target spread over every real candidate, so that the clone is not
certain and PPO still tries the others), the critic (if
asked) the decisions' discounted returns (PPO's discount per decision; episodes cut by
the time limit are not bootstrapped). With observation normalisation the statistics
are set from these states first. The report gives the clone's agreement with the
planner on the states it learned from.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import torch
import torch.nn.functional as F

from toolkit.rl.distributions import MaskedCategoricalDistribution
from toolkit.rl.selector_config import MASK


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
    """Clone the planner of ``trainer``'s ``DecisionVecEnv`` into its actor (module doc)."""
    t0 = time.perf_counter()
    env, actor, value = trainer.env, trainer.alg.actor, trainer.alg.critic
    obs_steps, experts, rewards, dones, outs = [], [], [], [], []
    with torch.inference_mode():
        for _ in range(decisions):
            obs = env.get_observations()
            obs_steps.append(obs.clone())
            expert = torch.from_numpy(env.expert.copy())
            experts.append(expert)
            _, r, d, extras = env.step(expert.float().unsqueeze(-1))
            rewards.append(r.clone())
            dones.append(d.clone().bool())
            outs.append(extras["time_outs"].clone())
            trainer.env_steps += env.num_envs * env.sim_steps_per_step
            env.finished = []
    gamma = trainer.rl_cfg["algorithm"]["gamma"]
    returns = torch.zeros(decisions, env.num_envs)
    acc = torch.zeros(env.num_envs)
    for s in range(decisions - 1, -1, -1):  # the last steps' returns stop at the recording's end
        acc = rewards[s] + gamma * acc * (~dones[s]).float()
        returns[s] = acc
    obs_all = torch.cat(obs_steps)
    expert_all = torch.cat(experts)
    ret_all = returns.reshape(-1)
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
