# Camera-frontier rollouts for the behaviour-cloning warm start of train_default.yaml:
# 4 episodes on each of the 36 worlds of the procedural train split (144 episodes,
# about 144k transitions), each from its own random start, with the policy's sensors
# and crops (train_default.yaml's sim settings: the dataset must match them).
#   autosearch collect --config data/configs/bc_cfe.yaml --method camera-frontier --out datasets/cfe-train-v0
# and train_guided.yaml's, the guide-follower's rollouts with the guide's values:
#   autosearch collect --config data/configs/bc_cfe.yaml --method guide-follower --guide camera-frontier --out datasets/follower-guided-train-v0
worlds: ../worlds/procedural.h5
split: train
episodes: 4
envs: 36
seed: 0
sim:
  random_start: true
  crop_size: 16
  crop_resolution: 0.5
  crop_scales: [1, 4]
methods:
  camera-frontier: {alpha_range: [0.25, 0.75]}
  map-frontier: {alpha_range: [0.0, 1.0]}
