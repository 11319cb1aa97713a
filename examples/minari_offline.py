"""Offline RL from an autosearch dataset through Minari: behaviour cloning of the
collected planner, then one episode of the clone in the env Minari recovers.

    autosearch collect --method camera-frontier --worlds data/worlds/procedural.h5 \\
        --world tunnel100_train_000 --episodes 4 --envs 4 --max-steps 200 \\
        --out ~/.minari/datasets/autosearch/cfe-v0
    python examples/minari_offline.py autosearch/cfe-v0

The observations are the Gymnasium env's (a Dict of LiDAR, map and searched codes, last
action, time); the actions are (v m/s, w rad/s), so the clone steps the env directly.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import minari
import numpy as np
import torch
import torch.nn as nn


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("dataset", help="Minari dataset id, e.g. autosearch/cfe-v0")
    p.add_argument("--epochs", type=int, default=20)
    args = p.parse_args()
    torch.manual_seed(0)
    data = minari.load_dataset(args.dataset)
    space = data.observation_space
    obs, actions = [], []
    for episode in data.iterate_episodes():
        steps = len(episode)  # the final observation has no action
        obs.append(np.stack([gym.spaces.flatten(space, {k: v[t] for k, v in episode.observations.items()})
                             for t in range(steps)]))
        actions.append(episode.actions)
    x = torch.as_tensor(np.concatenate(obs), dtype=torch.float32)
    y = torch.as_tensor(np.concatenate(actions), dtype=torch.float32)
    mean, std = x.mean(0), x.std(0) + 1e-6
    low, high = torch.as_tensor(data.action_space.low), torch.as_tensor(data.action_space.high)
    clone = nn.Sequential(nn.Linear(x.shape[1], 128), nn.ReLU(), nn.Linear(128, 2), nn.Sigmoid())
    optim = torch.optim.Adam(clone.parameters(), lr=1e-3)
    for epoch in range(args.epochs):
        loss = ((low + (high - low) * clone((x - mean) / std) - y) ** 2).mean()
        optim.zero_grad()
        loss.backward()
        optim.step()
    print(f"{args.dataset}: {data.total_episodes} episodes, {len(x):,} transitions; behaviour-cloning loss "
          f"{loss.item():.4f} after {args.epochs} epochs")

    env = data.recover_environment()  # the env the data came from: its worlds and simulator settings
    ob, _ = env.reset(seed=0)
    done, steps = False, 0
    while not done:
        flat = torch.as_tensor(gym.spaces.flatten(space, ob), dtype=torch.float32)
        with torch.no_grad():
            action = (low + (high - low) * clone((flat - mean) / std)).numpy()
        ob, reward, terminated, truncated, info = env.step(action)
        done, steps = terminated or truncated, steps + 1
    s = info["search"]
    print(f"the clone in the recovered env: {s['searched_m2']:.0f} m² searched in {steps} steps "
          f"({'collision' if terminated else 'time limit'})")


if __name__ == "__main__":
    main()
