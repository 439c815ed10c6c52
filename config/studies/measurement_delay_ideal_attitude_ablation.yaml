# Ablation for measurement_delay.yaml: the delayed cells with the plant's attitude response
# made ideal (the body takes the attitude setpoint at once and the thrust equals its command:
# Assumption 1 held exactly, so the translation is eq. 6; offline only). It separates what the
# delay does to the law itself (on eq. 6 the delayed law is linear: docs/studies.md gives its
# spectral radius) from what the attitude response adds.
#   ros2 run mission_runner study config/studies/measurement_delay_ideal_attitude_ablation.yaml
config: ../paper_mission.yaml
seeds: {start: 0, count: 1000}
axes:
  quad_sim_node.observation_rate: [10.0, 20.0, 50.0]   # Hz, rate of /quad/pose and /quad/twist
  quad_sim_node.measurement_delay: [1, 2, 3]   # observation periods the measurement lags
  quad_sim_node.ideal_attitude: [true]   # -, Assumption 1 exact (offline only)
