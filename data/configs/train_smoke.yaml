# Under a minute on a 2-core machine: every part of training runs (curriculum, PPO,
# checkpoints, episodes.csv); the policy learns little. The procedural curriculum
# without SubT layouts (subt_top: false), 250-step episodes.
worlds: ../worlds/procedural.h5
subt_worlds: ../worlds/subt.h5
envs: 128
iterations: 30
seed: 0
checkpoint_every: 10
sim:
  max_steps: 250
  crop_size: 16
  crop_resolution: 0.5
  crop_scales: [1, 4]
curriculum:
  mode: levels
  subt_top: false
ppo:
  num_steps_per_env: 32
