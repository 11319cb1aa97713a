# The default training run: a behaviour-cloning warm start on camera-frontier rollouts
# of the procedural train split, then PPO under the curriculum (100 -> 200 -> 300 m,
# easy -> hard, SubT layouts on top), behind the LiDAR safety stop, for 30 minutes of
# wall time, the warm start included (time_limit_s; the iteration cap is far above what
# 30 minutes run on a 2-core machine). A Gaussian head with ReLU behind the safety stop,
# chosen on 150-iteration runs. First collect the dataset:
#   autosearch collect --config data/configs/bc_cfe.yaml --method camera-frontier --out datasets/cfe-train-v0
#   autosearch train --config data/configs/train_default.yaml --out runs/ppo
# What it and the alternatives tried searched: docs/results/ (the entries from
# 2026-12-15 on: training-design-choices, ppo-default-30-minutes, ppo-one-change-tries).
worlds: ../worlds/procedural.h5
subt_worlds: ../worlds/subt.h5
envs: 512
iterations: 4000
time_limit_s: 1800
seed: 0
checkpoint_every: 50
safety_stop: true
reward_scale: 0.1
sim:
  crop_size: 16
  crop_resolution: 0.5
  crop_scales: [1, 4]
model:
  distribution: gaussian
  activation: relu
  init_std: 0.5
ppo:
  num_steps_per_env: 32
  num_learning_epochs: 2
  num_mini_batches: 4
warm_start:
  dataset: ../../datasets/cfe-train-v0
  epochs: 4
