"""Deep RL search: an rsl-rl VecEnv over the simulator, the paper's actor-critic, a
curriculum across worlds, behaviour-cloning warm starts, PPO training, checkpoints and
the learned policy as the ``ppo`` method. Imports torch: load it only where needed."""
