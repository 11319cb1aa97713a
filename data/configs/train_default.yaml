# The default training run: a behaviour-cloning warm start on camera-frontier rollouts
# of the procedural train split, then PPO under the curriculum (100 -> 200 -> 300 m,
# easy -> hard, SubT layouts on top), behind the LiDAR safety stop, for 30 minutes of
# this 2-core machine, the warm start included (time_limit_s; on the quiet machine with
# the default threads that was 3,102 iterations of 512 envs x 32 steps, 50.8M
# env-steps, well under the iteration cap). First collect the dataset:
#   autosearch collect --config data/configs/bc_cfe.yaml --method camera-frontier --out datasets/cfe-train-v0
#   autosearch train --config data/configs/train_default.yaml --out runs/ppo
# Choices measured on 150-iteration runs, evaluated on the held-out procedural test
# split (mean searched m² in 500 s, 72 episodes): Beta/ELU 702 (22 collisions), Gaussian/
# ReLU 685 (28), Gaussian/ReLU behind the safety stop 703 (0 collisions), a -1000
# collision penalty 636, gamma 0.995 553, a third crop scale (128 m) 654; camera
# frontier at alpha 0.5: 907. Tried on 30-minute runs, each below this config's 867
# (seed 0) on the procedural test split (144 episodes): curriculum.review 0.6 (835), sim.
# random_start true (708), sim.crop_size 24 (743), sim.crop_scales [1, 4, 16] (747),
# ppo.entropy_coef 0.02 (the std diverged), model.rnn gru (733, half the env-steps/s),
# sim.crop_scales [1, 2, 4] (779), warm_start.extra with DAgger labels from
# dagger_cfe.yaml (748, on a slower day: 28.4M env-steps), warm_start.dataset of
# map-frontier rollouts (BC alone 697 against 537; after PPO 746, the same day, 32.1M).
# The same config with seed 1 gave 776, so only the runs below that (708-748) fall
# outside the spread of seeds; see the README's results.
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
