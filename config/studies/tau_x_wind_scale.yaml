# The time of convergence tau (eq. 21) against the wind: the paper's condition (22),
# tau^i < s_0^i / (2 delta_d^i), made visible. delta_d comes from the guidance's design
# bounds (Table 2), which stay; the plant's wind bounds and standard deviation are scaled, so
# at wind_scale > 1 the real disturbance leaves the design band (docs/studies.md).
#   ros2 run mission_runner study config/studies/tau_x_wind_scale.yaml
config: ../paper_mission.yaml     # the paper's mission, vehicle (Table 1) and controller (Table 2)
seeds: {start: 0, count: 1000}    # wind seeds, the same in every cell
axes:
  smc_guidance_node.convergence_steps:   # samples of T (T = 0.1 s); Table 2 lists 60
    - [20, 20, 20]
    - [40, 40, 40]
    - [60, 60, 60]
    - [80, 80, 80]
    - [100, 100, 100]
  wind_scale: [0.5, 1.0, 2.0]     # -, factor on the plant's wind bounds and standard deviation
