# Ablation for tau_x_wind_scale.yaml: the same tau and wind cells with the plant's attitude
# response made ideal (the body takes the attitude setpoint at once and the thrust equals its
# command: Assumption 1 of the paper held exactly; an offline-only switch, quad_sim_node
# refuses it). Against the full plant's cells it shows what the attitude loop and the rotors
# cost the band at each tau (docs/studies.md).
#   ros2 run mission_runner study config/studies/tau_ideal_attitude_ablation.yaml
config: ../paper_mission.yaml
seeds: {start: 0, count: 1000}
axes:
  smc_guidance_node.convergence_steps:   # samples of T (T = 0.1 s); Table 2 lists 60
    - [20, 20, 20]
    - [40, 40, 40]
    - [60, 60, 60]
  wind_scale: [0.5, 1.0]          # -, factor on the plant's wind bounds and standard deviation
  quad_sim_node.ideal_attitude: [true]   # -, Assumption 1 exact (offline only)
