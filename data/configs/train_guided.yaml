# train_default.yaml with a frontier guide: camera frontier exploration plans beside the
# policy on the robot's own maps (never the ground truth) and four more state values
# give the bearing of its path 1 m ahead and the distance left to its goal
# (toolkit/frontier/guide.py; the path keeps 0.3 m beyond the robot's radius from
# walls, guide.clearance), so the policy can see which way the unsearched space lies
# beyond its crops. The warm start clones guide-follower, a robot that only heads along
# that path, from its rollouts with the guide's values (collect --guide): its action is
# a function of what the policy sees, so the clone searches as much as it does. The
# guide's planning takes most of the loop's time, so 30 minutes run far fewer
# iterations than train_default.yaml. Results:
# docs/results/2026-12-24-guided-ppo-follower-warm-start.md.
# First collect the dataset (under a minute):
#   autosearch collect --config data/configs/bc_cfe.yaml --method guide-follower --guide camera-frontier --out datasets/follower-guided-train-v0
#   autosearch train --config data/configs/train_guided.yaml --out runs/ppo_guided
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
  dataset: ../../datasets/follower-guided-train-v0
  epochs: 4
guide:
  method: camera-frontier
