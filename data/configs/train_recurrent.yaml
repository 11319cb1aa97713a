# train_default.yaml with a recurrent actor-critic: a GRU (128 wide) before the heads,
# and rollouts of 128 steps (64 s) so that the update backpropagates through a minute
# of the episode (rsl-rl's recurrent update goes no further back than one rollout;
# with train_default's 32 steps, a GRU run searched 733 m²). Mini-batches of 32 envs.
# 30 minutes on the quiet 2-core machine, the warm start included: 286 iterations,
# 18.7M env-steps (10.4k env-steps/s; small tests ran beside it). Held-out procedural
# test split: 877 m² (train_default: 867 and 776 for seeds 0 and 1; CFE's best 918),
# 16 urban starts lost; SubT held-out: 2,481 (CFE 2,007). Seed 1: 806 (24 lost), 2,507;
# so the two seeds span 806-877, as the default's span 776-867.
# With model.critic_rnn: false (no GRU in the critic) the same 30 minutes gave 25.2M
# env-steps and 771 m² (25 urban and 7 tunnel starts lost): the critic keeps its
# memory here. Rollouts of 256 steps gave 128 iterations and 656 m² (39 urban and 12
# tunnel starts lost), ppo.gamma 0.995 773 m² (28 and 9).
# On a slower day (173-208 iterations in 30 minutes): curriculum.mode none 830 m²;
# sim.crop_pooling true (with a dataset collected with it) 899 and 737 at seeds 0 and 1.
#   autosearch collect --config data/configs/bc_cfe.yaml --method camera-frontier --out datasets/cfe-train-v0
#   autosearch train --config data/configs/train_recurrent.yaml --out runs/ppo_gru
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
  rnn: gru
  init_std: 0.5
ppo:
  num_steps_per_env: 128
  num_learning_epochs: 2
  num_mini_batches: 16
warm_start:
  dataset: ../../datasets/cfe-train-v0
  epochs: 4
