# Held-out evaluation on three SubT layouts (schematic interiors) that the curriculum
# never trains on: Urban Circuit Practice 03 (the paper's world) and two urban circuit
# worlds standing in for the unpublished Alpha and Beta courses. 16 episodes per world
# from random starts;
# a trained policy evaluates with its checkpoint's sensors and crops.
worlds: ../worlds/subt.h5
world_names: [urban_circuit_practice_03, urban_circuit_01, urban_circuit_05]
episodes: 16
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
