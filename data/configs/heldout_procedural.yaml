# Held-out evaluation on the 18 worlds of the procedural test split (never trained on):
# 8 episodes per world, each from its own random start (the same starts for every
# method: they come from the seed), 1000 steps of 0.5 s. A trained policy (method ppo)
# evaluates with its checkpoint's sensors and crops; the planners do not read the crops.
#   autosearch eval --config data/configs/heldout_procedural.yaml --method camera-frontier --alpha 0.5 --out runs/cfe_test
#   autosearch eval --config data/configs/heldout_procedural.yaml --method ppo --checkpoint runs/ppo --out runs/ppo_test
worlds: ../worlds/procedural.h5
split: test
episodes: 8
envs: 48
seed: 100
sim:
  random_start: true
methods:
  camera-frontier: {alpha_range: [0.25, 0.75]}
  map-frontier: {alpha_range: [0.0, 1.0]}
  oracle-camera-frontier: {alpha_range: [0.25, 0.75]}
  oracle-map-frontier: {alpha_range: [0.0, 1.0]}
  random: {}
  ppo: {}
  ppo-safe: {}
  ppo-fallback: {}
