# The paper's frontier protocol: Camera Frontier Exploration with alpha drawn uniformly
# from (0.25, 0.75), Map Frontier Exploration with alpha from (0, 1), on Urban Circuit
# Practice 03 (SubT layout, schematic interiors), 1000-step episodes of 0.5 s, the
# paper's robot and sensors (the SimConfig defaults).
worlds: ../worlds/subt.h5
world_names: [urban_circuit_practice_03]
episodes: 64
envs: 64
seed: 0
sim: {}
methods:
  camera-frontier: {alpha_range: [0.25, 0.75]}
  map-frontier: {alpha_range: [0.0, 1.0]}
  oracle-camera-frontier: {alpha_range: [0.25, 0.75]}
  oracle-map-frontier: {alpha_range: [0.0, 1.0]}
  random: {}
