# Model error: the guidance keeps its configured mass m = 1 kg (eqs. 5, 11, 15-16, Table 1)
# while the plant's mass moves from -20 % to +20 %: how large an error the law absorbs.
# The attitude PD and its allocation do not use the mass; the wind is the paper's.
#   ros2 run mission_runner study config/studies/plant_mass_error.yaml
config: ../paper_mission.yaml
seeds: {start: 0, count: 1000}
axes:
  quad_sim_node.mass: [0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2]   # kg, the plant's m
