# The inner loop's rate against the wind: the attitude PD (and the published state) at 100 ..
# 1000 Hz, each a whole divisor of the 1 kHz physics rate and of T's ticks, at three wind
# scales. The runner's part of scripts/inner_loop_study.py's `rates` (band fraction and
# TV(u) per axis); the torque sign-change rate and the thrust deficit stay in that script
# (docs/studies.md says why).
#   ros2 run mission_runner study config/studies/attitude_rate_x_wind_scale.yaml
config: ../paper_mission.yaml
seeds: {start: 0, count: 1000}
axes:
  attitude_rate: [100.0, 200.0, 250.0, 500.0, 1000.0]   # Hz, the shared /** attitude_rate
  wind_scale: [1.0, 2.0, 5.0]     # -, factor on the plant's wind bounds and standard deviation
