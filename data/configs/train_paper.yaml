# The paper's set-up: one policy trained on three urban worlds mixed — Urban Circuit
# Practice 03 and two stand-ins for the unpublished Urban Alpha and Beta courses
# (urban_circuit_01 and urban_circuit_05, SubT layouts with schematic interiors) — with
# the paper's reward (newly searched m² per second, -200 on collision). The paper ran
# about 550,000 episodes with GA3C; here PPO for 2 hours of this 2-core machine.
#   autosearch train --config data/configs/train_paper.yaml --out runs/paper
worlds: ../worlds/procedural.h5
subt_worlds: ../worlds/subt.h5
envs: 1024
iterations: 100000
time_limit_s: 7200
checkpoint_every: 50
seed: 0
curriculum:
  mode: paper
  paper_worlds: [urban_circuit_practice_03, urban_circuit_01, urban_circuit_05]
sim:
  crop_size: 16
  crop_resolution: 0.5
  crop_scales: [1, 4]
