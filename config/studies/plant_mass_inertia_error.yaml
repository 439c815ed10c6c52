# Model error in mass and inertia (issue 27): the guidance keeps its configured mass m = 1 kg
# (eqs. 5, 11, 15-16, Table 1) and the attitude PD its gains (Section 4.1, tuned for Table 1's
# J), while the plant's mass moves from -30 % to +45 % and its inertia J (all three diagonal
# entries) from 0.5x to 4x Table 1's. The paper's wind. plant_mass_error.yaml is the inertia-1x
# row of it at 0.8 .. 1.2 kg.
#   ros2 run mission_runner study config/studies/plant_mass_inertia_error.yaml
config: ../paper_mission.yaml     # the paper's mission, vehicle (Table 1) and controller (Table 2)
seeds: {start: 0, count: 1000}    # wind seeds, the same in every cell
max_duration: 60.0                # s of sim time: 1.6x the slowest mission of the pilot (37.8 s;
                                  # of the full run, 37.9 s without a flip); a vehicle that
                                  # flipped is not flown on to the config's 120 s
axes:
  quad_sim_node.mass: [0.7, 0.75, 0.8, 0.9, 0.99, 1.0, 1.01, 1.1, 1.2, 1.4, 1.45]   # kg, the plant's m
  quad_sim_node.inertia:          # kg m^2, the plant's diagonal of J: 0.5x, 1x, 2x, 4x Table 1's
    - [0.00855, 0.00855, 0.0143]
    - [0.0171, 0.0171, 0.0286]
    - [0.0342, 0.0342, 0.0572]
    - [0.0684, 0.0684, 0.1144]
