# The LiDAR-range study (tools/sensitivity.sh): the paper's frontier protocol
# (CFE alpha ~ U(0.25, 0.75), MFE alpha ~ U(0, 1), 1000-step episodes of 0.5 s, the
# paper's robot and camera) with a 10 m LiDAR and a random start per episode, so
# episodes differ and every method gets the same starts. Worlds are given on the
# command line (--worlds, --world): SubT layouts and procedural test worlds.
worlds: ../worlds/subt.h5
episodes: 16
envs: 16
seed: 0
sim: {lidar_range: 10.0, random_start: true}
methods:
  camera-frontier: {alpha_range: [0.25, 0.75]}
  map-frontier: {alpha_range: [0.0, 1.0]}
  oracle-camera-frontier: {alpha_range: [0.25, 0.75]}
  oracle-map-frontier: {alpha_range: [0.0, 1.0]}
  random: {}
