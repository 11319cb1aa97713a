"""Stable-Baselines3's PPO on the registered env (pip install -e '.[sb3]').

    python examples/sb3_ppo.py --timesteps 20000

SB3 vectorises the single env itself; its MultiInputPolicy reads the Dict observation
(the crops are small uint8 code grids, not images, so they are flattened).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env

import toolkit.gym_env  # noqa: F401  (registers autosearch/Search-v0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worlds", default="data/worlds/procedural.h5")
    p.add_argument("--world", nargs="*", default=["tunnel100_train_000"])
    p.add_argument("--timesteps", type=int, default=2048)
    p.add_argument("--max-steps", type=int, default=200)
    args = p.parse_args()
    settings = {"worlds": args.worlds, "world_names": args.world, "sim": {"max_steps": args.max_steps,
                                                                          "crop_size": 16, "crop_scales": [1, 4]}}
    # PPO's Gaussian acts best on [-1, 1]²; the wrapper maps it to (v m/s, w rad/s)
    env = make_vec_env("autosearch/Search-v0", n_envs=4, seed=0, env_kwargs=settings,
                       wrapper_class=lambda e: gym.wrappers.RescaleAction(e, -1.0, 1.0))
    model = PPO("MultiInputPolicy", env, n_steps=256, batch_size=256, seed=0, verbose=0)
    model.learn(total_timesteps=args.timesteps)
    rewards = [info["r"] for info in model.ep_info_buffer]
    print(f"SB3 PPO: {model.num_timesteps} steps, {len(rewards)} episodes, mean return "
          f"{sum(rewards) / max(len(rewards), 1):.1f}")


if __name__ == "__main__":
    main()
