# train_default.yaml with a frontier guide: camera frontier exploration plans beside the
# policy on the robot's own maps (never the ground truth) and four more state values
# give the bearing of its path 1 m ahead and the distance left to its goal
# (toolkit/frontier/guide.py), so the policy can see which way the unsearched space
# lies beyond its crops. The warm start's dataset holds the guide's values at every
# observation (collect --guide), so behaviour cloning already teaches following it.
# Measured (30 minutes, 450 / 437 iterations, 7.4M / 7.2M env-steps: the guide's
# planning takes most of the loop's time; held-out procedural test split, 144
# episodes): seed 0 873 m², seed 1 853, against camera frontier's 918 at its best
# alpha; SubT courses 2,331 and 2,403 against its 2,007. The warm start alone: 841.
# First collect the dataset:
#   autosearch collect --config data/configs/bc_cfe.yaml --method camera-frontier --guide camera-frontier --out datasets/cfe-guided-train-v0
#   autosearch train --config data/configs/train_guided.yaml --out runs/ppo_guided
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
  dataset: datasets/cfe-guided-train-v0
  epochs: 4
guide:
  method: camera-frontier
