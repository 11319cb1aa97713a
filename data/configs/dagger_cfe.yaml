# DAgger labels for the warm start: a trained policy drives on the procedural train
# split, camera frontier exploration (alpha 0.5) is asked what it would do at every
# step, and its actions are stored as infos/expert_action (144 episodes, the starts
# and sim settings of bc_cfe.yaml). The planner replans at every step from where the
# policy took the robot, and never blacklists a waypoint for being late: the policy,
# not the planner, failed to reach it.
#   autosearch collect --config data/configs/dagger_cfe.yaml --method ppo --checkpoint runs/bc/checkpoints/bc.pt \
#       --expert camera-frontier --out datasets/dagger-v0
# then train with warm_start.extra: [../../datasets/dagger-v0] (paths in a config are read beside it)
# beside warm_start.dataset.
# Results (one round did not improve the warm start, nor PPO after it):
# docs/results/2026-12-23-dagger-labels.md.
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
frontier:
  replan_interval: 1
  deadline_slack: 1000000
