# Ablation for position_noise_x_wind_scale.yaml: the same position noise at the paper's wind
# with the plant's attitude response made ideal (the body takes the attitude setpoint at once
# and the thrust equals its command: Assumption 1 held exactly, so the translation is eq. 6;
# offline only). This is the model docs/noise_bound.md derives the noisy band for; against the
# full plant's cells it shows what the attitude response adds to the noise's cost.
#   ros2 run mission_runner study config/studies/position_noise_ideal_attitude_ablation.yaml
config: ../paper_mission.yaml
seeds: {start: 0, count: 1000}
axes:
  quad_sim_node.position_noise_std:   # m, std per world axis (x, y, z) of the position noise
    - [0.005, 0.005, 0.005]
    - [0.01, 0.01, 0.01]
    - [0.02, 0.02, 0.02]
    - [0.03, 0.03, 0.03]
    - [0.04, 0.04, 0.04]
    - [0.05, 0.05, 0.05]
  quad_sim_node.ideal_attitude: [true]   # -, Assumption 1 exact (offline only)
