# train_default.yaml with a recurrent actor-critic: a GRU (128 wide) before the heads,
# and rollouts of 128 steps (64 s) so that the update backpropagates through a minute
# of the episode (rsl-rl's recurrent update goes no further back than one rollout;
# with train_default's 32 steps the GRU is taught only what pays within 16 s).
# Mini-batches of 32 envs. 30 minutes, the warm start included, as train_default.yaml.
# The critic keeps its GRU (model.critic_rnn). Results of this config and its variants
# (critic without GRU, 256-step rollouts, gamma 0.995, curriculum mode none, pooled
# crops): docs/results/2026-12-15-recurrent-policy.md and 2026-12-19-crop-pooling.md.
#   autosearch collect --config data/configs/bc_cfe.yaml --method camera-frontier --out datasets/cfe-train-v0
#   autosearch train --config data/configs/train_recurrent.yaml --out runs/ppo_gru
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
  rnn: gru
  init_std: 0.5
ppo:
  num_steps_per_env: 128
  num_learning_epochs: 2
  num_mini_batches: 16
warm_start:
  dataset: ../../datasets/cfe-train-v0
  epochs: 4
