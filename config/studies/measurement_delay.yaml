# Measurement delay (issue 27): /quad/pose and /quad/twist carry the state of 0 .. 3
# observation periods ago, at four observation rates, so the delay runs from 0 to 300 ms in
# steps of 10, 20, 50 and 100 ms. 10 Hz is the default (1/T: a delay of one period is a whole
# guidance tick); the faster rates give the delays of a motion-capture or GNSS receiver below
# one tick (the guidance still reads at its ticks, every T = 0.1 s). Delay 0 is the same flight
# at every rate (noise off). The paper's wind; no noise.
#   ros2 run mission_runner study config/studies/measurement_delay.yaml
config: ../paper_mission.yaml     # the paper's mission, vehicle (Table 1) and controller (Table 2)
seeds: {start: 0, count: 1000}    # wind seeds, the same in every cell
axes:
  quad_sim_node.observation_rate: [10.0, 20.0, 50.0, 100.0]   # Hz, rate of /quad/pose and /quad/twist
  quad_sim_node.measurement_delay: [0, 1, 2, 3]   # observation periods the measurement lags
