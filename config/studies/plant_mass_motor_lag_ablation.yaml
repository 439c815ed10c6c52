# Ablation for plant_mass_inertia_error.yaml: the plant's mass 1 % under, at and 1 % over the
# guidance's m = 1 kg with the motors' first-order lag switched off (motor_time_constant 0:
# each rotor takes its commanded speed at once). Against the full plant's cells it shows how
# much of the z band's response to a 1 % mass error comes from the motor lag (docs/studies.md).
#   ros2 run mission_runner study config/studies/plant_mass_motor_lag_ablation.yaml
config: ../paper_mission.yaml
seeds: {start: 0, count: 1000}
axes:
  quad_sim_node.mass: [0.99, 1.0, 1.01]   # kg, the plant's m
  quad_sim_node.motor_time_constant: [0.0]   # s, motor-drive lag; 0 = none (ablation)
