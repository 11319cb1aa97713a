# A learned frontier selector: every 10 steps (5 s) the policy chooses camera
# frontier's next waypoint among its candidates (up to 32, with their path lengths,
# utilities, bearings and the planner's own scores), attention over the set, and
# guide-follower's controller drives the planner's path there (selector.driver: guide;
# toolkit/rl/decisions.py). Taking the planner's own choice, it is guide-follower. The
# warm start clones the planner's own choices (alpha 0.25) online, a fifth of the
# target spread over the other candidates so that PPO still tries them, then PPO under
# the curriculum for 30 minutes of wall time, the warm start included. A fixed step
# size: the adaptive schedule raised it to 0.01 on the near-certain clone and the
# choices' entropy collapsed. Entropy 0.03: at 0.01 PPO never left the clone with this
# driver, at 0.05 it left the planner's choices almost always and searched less
# (docs/results/2026-12-25-selector-guide-driver.md). The guide's path keeps the
# planners' clearance (selector.clearance: 0.02), not guide-follower's 0.3 m, which
# held the robot inside the safety stop's margin in cluttered rooms
# (docs/results/2026-12-25-selector-guide-clearance.md). selector.driver: planner
# (CFE's own follower drives) searches less on the held-out sets
# (docs/results/2026-12-24-learned-frontier-selector.md).
#   autosearch train --config data/configs/train_frontier.yaml --out runs/ppo_frontier
# or clone a dataset of camera frontier's decisions instead of the online clone:
#   autosearch collect --config data/configs/bc_cfe.yaml --method camera-frontier --alpha 0.25 --decisions 32 --set decisions.driver=guide --set decisions.clearance=0.02 --out datasets/cfe-decisions-train-v0
#   autosearch train --config data/configs/train_frontier.yaml --warm-start datasets/cfe-decisions-train-v0 --out runs/ppo_frontier
worlds: ../worlds/procedural.h5
subt_worlds: ../worlds/subt.h5
envs: 128
iterations: 4000
time_limit_s: 1800
seed: 0
checkpoint_every: 20
reward_scale: 0.01
sim:
  crop_size: 0
model:
  crop_encoder: none
  activation: elu
  obs_normalization: true
selector:
  method: camera-frontier
  alpha: 0.25
  candidates: 32
  interval: 10
  layers: 1
  driver: guide
  clearance: 0.02
ppo:
  num_steps_per_env: 16
  num_learning_epochs: 2
  num_mini_batches: 4
  schedule: fixed
  learning_rate: 0.0001
  entropy_coef: 0.03
warm_start:
  expert_decisions: 100
  label_smoothing: 0.2
  epochs: 10
  batch_size: 512
  learning_rate: 0.001
