"""PPO in the style of CleanRL (one file, plain torch) on the registered Gymnasium env.

    python examples/cleanrl_ppo.py --iterations 20 --max-steps 200

Gymnasium's own wrappers do the plumbing: the Dict observation is flattened and
normalised, actions are squashed to [-1, 1]² and rescaled to (v m/s, w rad/s). The
env autoresets on the next step (Gymnasium's default): the step after an episode ends
only resets that env, so it is left out of the update.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn

import toolkit.gym_env  # noqa: F401  (registers autosearch/Search-v0)


def make_env(args) -> gym.vector.VectorEnv:
    env = gym.make_vec("autosearch/Search-v0", num_envs=args.envs, worlds=args.worlds, world_names=args.world,
                       sim={"max_steps": args.max_steps, "crop_size": 16, "crop_scales": [1, 4]})
    env = gym.wrappers.vector.FlattenObservation(env)
    env = gym.wrappers.vector.NormalizeObservation(env)
    env = gym.wrappers.vector.RescaleAction(env, -1.0, 1.0)
    return gym.wrappers.vector.RecordEpisodeStatistics(env)


class Agent(nn.Module):
    def __init__(self, obs_dim: int):
        super().__init__()
        self.critic = nn.Sequential(nn.Linear(obs_dim, 64), nn.Tanh(), nn.Linear(64, 1))
        self.actor = nn.Sequential(nn.Linear(obs_dim, 64), nn.Tanh(), nn.Linear(64, 2), nn.Tanh())
        self.log_std = nn.Parameter(torch.full((2,), -0.5))

    def act(self, obs, action=None):
        dist = torch.distributions.Normal(self.actor(obs), self.log_std.exp())
        action = dist.sample() if action is None else action
        return action, dist.log_prob(action).sum(1), dist.entropy().sum(1), self.critic(obs).squeeze(1)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worlds", default="data/worlds/procedural.h5")
    p.add_argument("--world", nargs="*", default=["tunnel100_train_000", "urban100_train_000"])
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--steps", type=int, default=64, help="rollout length per env")
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--max-steps", type=int, default=200, help="episode length")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    torch.manual_seed(args.seed)
    env = make_env(args)
    agent = Agent(env.single_observation_space.shape[0])
    optim = torch.optim.Adam(agent.parameters(), lr=3e-4)
    obs, _ = env.reset(seed=args.seed)
    obs = torch.as_tensor(obs)
    resetting = np.zeros(args.envs, bool)  # this step only resets the env (NEXT_STEP autoreset)
    returns = []
    for it in range(1, args.iterations + 1):
        t0 = time.perf_counter()
        batch = {k: [] for k in ("obs", "action", "logp", "value", "reward", "done", "valid")}
        for _ in range(args.steps):
            with torch.no_grad():
                action, logp, _, value = agent.act(obs)
            nxt, reward, term, trunc, info = env.step(action.clamp(-1, 1).numpy())
            for k, v in zip(batch, (obs, action, logp, value, reward, term | trunc, ~resetting)):
                batch[k].append(torch.as_tensor(v, dtype=torch.float32))
            if "episode" in info:
                returns += info["episode"]["r"][info["_episode"]].tolist()
            resetting = term | trunc
            obs = torch.as_tensor(nxt)
        b = {k: torch.stack(v) for k, v in batch.items()}
        with torch.no_grad():  # GAE, each rollout step t against t + 1 (0.99, 0.95)
            values = torch.cat([b["value"], agent.act(obs)[3][None]])
            adv, last = torch.zeros_like(b["reward"]), 0.0
            for t in reversed(range(args.steps)):
                keep = 1.0 - b["done"][t]
                delta = b["reward"][t] + 0.99 * values[t + 1] * keep - values[t]
                last = delta + 0.99 * 0.95 * keep * last
                adv[t] = last
            ret = adv + values[:-1]
        valid = b["valid"].bool().flatten()
        flat = {k: v.flatten(0, 1)[valid] for k, v in b.items() if k in ("obs", "action", "logp")}
        adv, ret = adv.flatten()[valid], ret.flatten()[valid]
        for _ in range(4):
            _, logp, entropy, value = agent.act(flat["obs"], flat["action"])
            ratio = (logp - flat["logp"]).exp()
            a = (adv - adv.mean()) / (adv.std() + 1e-8)
            loss = (-torch.min(ratio * a, ratio.clamp(0.8, 1.2) * a).mean() + 0.5 * ((value - ret) ** 2).mean()
                    - 0.01 * entropy.mean())
            optim.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(agent.parameters(), 0.5)
            optim.step()
        mean = f"{np.mean(returns[-20:]):.1f}" if returns else "-"
        print(f"iteration {it}: {args.envs * args.steps / (time.perf_counter() - t0):,.0f} steps/s, "
              f"{len(returns)} episodes, mean return of the last 20 {mean} (m²/s summed over steps)")


if __name__ == "__main__":
    main()
