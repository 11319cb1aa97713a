# Frontier rollouts and references for the smoke training runs (tools/fig8_runs.sh):
# the simulator of data/configs/train_smoke.yaml (250-step episodes, 16-cell crops at
# scales 1 and 4, so a behaviour-cloning dataset fits the policy's observations) on
# the 100 m procedural train worlds, where its curriculum starts.
worlds: ../worlds/procedural.h5
world_names: [tunnel100_train_000, tunnel100_train_001, tunnel100_train_002, tunnel100_train_003,
              tunnel100_train_004, tunnel100_train_005, urban100_train_000, urban100_train_001,
              urban100_train_002, urban100_train_003, urban100_train_004, urban100_train_005]
episodes: 8
envs: 24
seed: 0
sim: {max_steps: 250, crop_size: 16, crop_resolution: 0.5, crop_scales: [1, 4]}
methods:
  camera-frontier: {alpha_range: [0.25, 0.75]}
  map-frontier: {alpha_range: [0.0, 1.0]}
