# Ablation for measurement_delay.yaml: four of its delayed cells (50, 60 and 100 ms, where the
# full plant loses missions, and 100 ms at 10 Hz) with the plant's attitude response made
# ideal (the body takes the attitude setpoint at once and the thrust equals its command:
# Assumption 1 held exactly, so the translation is eq. 6; offline only). It separates what the
# delay does to the law itself (on eq. 6 the delayed law is linear: docs/studies.md gives its
# spectral radius) from what the attitude response adds.
#   ros2 run mission_runner study config/studies/measurement_delay_ideal_attitude_ablation.yaml
config: ../paper_mission.yaml
seeds: {start: 0, count: 1000}
max_duration: 60.0                # s of sim time: 1.8x the nominal mission (33 s); a flight that
                                  # diverges is not flown on to the config's 120 s
axes:
  quad_sim_node.observation_rate: [10.0, 20.0, 20.0, 50.0]   # Hz, rate of /quad/pose and /quad/twist
  quad_sim_node.measurement_delay: [1, 1, 2, 3]   # observation periods: 100, 50, 100, 60 ms
  quad_sim_node.ideal_attitude: [true]   # -, Assumption 1 exact (offline only)
zip: [[quad_sim_node.observation_rate, quad_sim_node.measurement_delay]]
