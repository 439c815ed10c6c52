# Measurement noise against the wind (issue 27): white Gaussian noise of the same standard
# deviation on all three axes of the position the guidance and the waypoint manager read
# (/quad/pose), 0 .. 5 cm, at three wind scales. The velocity (/quad/twist) and the PD's
# state stay true. Outputs both bands: band_*_z of s_k as the guidance computed it from the
# measured position, band_*_true_z of s_k of the true state (docs/noise_bound.md derives both).
#   ros2 run mission_runner study config/studies/position_noise_x_wind_scale.yaml
config: ../paper_mission.yaml     # the paper's mission, vehicle (Table 1) and controller (Table 2)
seeds: {start: 0, count: 1000}    # wind seeds, the same in every cell (the noise has its own stream)
axes:
  quad_sim_node.position_noise_std:   # m, std per world axis (x, y, z) of the position noise
    - [0.0, 0.0, 0.0]
    - [0.001, 0.001, 0.001]
    - [0.002, 0.002, 0.002]
    - [0.005, 0.005, 0.005]
    - [0.01, 0.01, 0.01]
    - [0.02, 0.02, 0.02]
    - [0.03, 0.03, 0.03]
    - [0.04, 0.04, 0.04]
    - [0.05, 0.05, 0.05]
  wind_scale: [0.5, 1.0, 2.0]     # -, factor on the plant's wind bounds and standard deviation
