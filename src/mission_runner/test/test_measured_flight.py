"""
The offline loop flown on measurements (quad_sim.measurement): what it reads and what it keeps.

Noise off (the default), the guidance and the PD read the true state itself and no source is
built; noise on, the wind of a seed stays the wind it draws with noise off, the history keeps
both what was read and the truth, and the guidance's input is the model's output for that
truth.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from mission_runner.closed_loop import ClosedLoop
from mission_runner.mission_config import MissionConfig
import numpy as np
from quad_sim.measurement import read_odometry, StateMeasurement
from quad_sim.measurement_params import MeasurementConfig

PAPER_MISSION = Path(__file__).resolve().parents[3] / 'config' / 'paper_mission.yaml'
TICK_NS = 100_000_000   # T, Table 2


def flown(measurement: MeasurementConfig, seconds: float = 4.0, seed: int = 4,
          observation_period_ns: int | None = None) -> ClosedLoop:
    mission = dataclasses.replace(MissionConfig.from_file(PAPER_MISSION, seed),
                                  measurement=measurement,
                                  observation_period_ns=observation_period_ns)
    loop = ClosedLoop(mission)
    loop.run(seconds)
    return loop


def test_the_paper_config_reads_the_true_state():
    mission = MissionConfig.from_file(PAPER_MISSION)
    assert mission.measurement == MeasurementConfig()   # config/paper_mission.yaml: all off
    assert mission.observation_ns == TICK_NS
    loop = flown(mission.measurement)
    assert loop.measurement is None and loop.odometry_noise is None
    h = loop.history.arrays()
    ticks = h['step_time_ns'] % TICK_NS == 0
    np.testing.assert_array_equal(h['tick_measured_position'], h['step_position'][ticks])
    np.testing.assert_array_equal(h['tick_measured_velocity'], h['step_velocity'][ticks])
    np.testing.assert_array_equal(h['step_measured_quaternion'], h['step_quaternion'])
    np.testing.assert_array_equal(h['step_measured_body_rates'], h['step_body_rates'])


def test_noise_leaves_the_wind_of_a_seed_as_it_is():
    quiet = flown(MeasurementConfig()).history.arrays()
    loud = flown(MeasurementConfig(position_noise_std=(0.05, 0.05, 0.05),
                                   velocity_bias_std=(0.02, 0.02, 0.02),
                                   attitude_noise_std=(0.01, 0.01, 0.01),
                                   body_rate_noise_std=(0.05, 0.05, 0.05), delay=1)
                 ).history.arrays()
    np.testing.assert_array_equal(loud['step_time_ns'], quiet['step_time_ns'])
    np.testing.assert_array_equal(loud['step_wind_force'], quiet['step_wind_force'])
    assert np.abs(loud['step_position'] - quiet['step_position']).max() > 1e-3   # it flew


def test_the_guidance_reads_the_models_measurement_of_the_true_state():
    """At 50 Hz with a delay of 2: tick k reads the measurement taken 40 ms before it."""
    config = MeasurementConfig(position_noise_std=(0.01, 0.02, 0.03),
                               velocity_noise_std=(0.01, 0.01, 0.01),
                               position_bias_std=(0.0, 0.0, 0.05), delay=2)
    period = 20_000_000
    h = flown(config, observation_period_ns=period).history.arrays()
    observed = h['step_time_ns'] % period == 0
    model = StateMeasurement(config, period, [4])
    published = [model.observe(p[None], v[None], q[None], w[None])
                 for p, v, q, w in zip(*(h[f'step_{name}'][observed] for name in (
                     'position', 'velocity', 'quaternion', 'body_rates')))]
    at_ticks = h['step_time_ns'][observed] % TICK_NS == 0
    positions = np.array([p[0][0] for p in published])[at_ticks]
    velocities = np.array([p[1][0] for p in published])[at_ticks]
    np.testing.assert_array_equal(h['tick_measured_position'], positions)
    np.testing.assert_array_equal(h['tick_measured_velocity'], velocities)
    late = h['step_position'][observed][np.flatnonzero(at_ticks)[1:] - 2]   # taken 2 earlier
    error = h['tick_measured_position'][1:] - late
    assert np.all(np.abs(error).max(axis=0) < 5 * 0.06)   # noise + bias, < 5 sigma a tick


def test_the_history_keeps_the_odometry_the_pd_read():
    config = MeasurementConfig(attitude_noise_std=(0.01, 0.01, 0.02),
                               body_rate_noise_std=(0.1, 0.1, 0.1))
    loop = flown(config, seconds=1.0)
    h = loop.history.arrays()
    noise = type(loop.odometry_noise)(config, [4]).draw(np.array([len(h['step_time_ns'])]))
    q, rates = read_odometry(h['step_quaternion'], h['step_body_rates'], noise[0])
    np.testing.assert_array_equal(h['step_measured_quaternion'], q)
    np.testing.assert_array_equal(h['step_measured_body_rates'], rates)
    assert not np.array_equal(q, h['step_quaternion'])
