"""
The compiled batch kernel against the numpy reference, and flights in stretches.

``BatchClosedLoop(kernel='compiled')`` (the default: the attitude steps between two ticks in
one call of ``mission_runner.flight_kernel``) must fly every row as ``kernel='numpy'`` (every
step in numpy calls on the batch, the former path) does: the same floating-point operations
in the same order, so the measured states are compared with tolerance 0 at every step, for
both controllers, every wind model and every plant switch of the ablation, and with the
measurement noise, bias and delay on. Flying in stretches (``run``) must equal flying step by
step, for the batch and for ``ClosedLoop``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from mission_runner.batch_loop import BatchClosedLoop
from mission_runner.closed_loop import ClosedLoop
from mission_runner.mission_config import MissionConfig
import numpy as np
import pytest
from quad_sim.measurement_params import MeasurementConfig

PAPER_MISSION = Path(__file__).resolve().parents[3] / 'config' / 'paper_mission.yaml'
SEEDS = [5, 6, 11]
NOISY = MeasurementConfig(
    position_noise_std=(0.01, 0.01, 0.005), velocity_noise_std=(0.02, 0.02, 0.01),
    position_bias_std=(0.01, 0.01, 0.02), position_bias_time_constant=20.0,
    velocity_bias_std=(0.0, 0.0, 0.005), delay=1, attitude_noise_std=(0.002, 0.002, 0.004),
    body_rate_noise_std=(0.01, 0.01, 0.01))
"""Every source of quad_sim.measurement on, at a few mm to cm; one observation period late."""


def noisy(mission: MissionConfig) -> MissionConfig:
    """Return ``mission`` measured with :data:`NOISY`, observed at 50 Hz (a 20 ms delay)."""
    return dataclasses.replace(mission, measurement=NOISY, observation_period_ns=20_000_000)


def mission_with(controller: str = 'smc', **plant) -> MissionConfig:
    """Return the paper mission; ``plant`` overrides PlantConfig fields."""
    mission = MissionConfig.from_file(PAPER_MISSION)
    setup = dataclasses.replace(mission.guidance_setup, controller=controller)
    return dataclasses.replace(mission, plant=dataclasses.replace(mission.plant, **plant),
                               guidance_setup=setup)


def fly_stepwise(mission: MissionConfig, seeds: list[int], max_duration: float,
                 kernel: str) -> tuple[BatchClosedLoop, np.ndarray]:
    """Return the batch flown one attitude step at a time, and every step's measured states."""
    loop = BatchClosedLoop(mission, seeds, kernel=kernel)
    end_ns = int(round(max_duration * 1e9))
    states = []
    while loop.time_ns <= end_ns and not loop.finished.all():
        loop.step()
        states.append(loop.measured_state)
    loop.finished[:] = True
    return loop, np.array(states)


def assert_same_results(got: dict, expected: dict) -> None:
    assert got.keys() == expected.keys()
    for name in expected:
        if expected[name].dtype.kind in 'biu':
            np.testing.assert_array_equal(got[name], expected[name], err_msg=name)
        else:
            # 1e-12: the per-step metrics take their square roots, hypot and atan2 from the
            # C library in the kernel and from numpy in the reference; the states themselves
            # are compared with tolerance 0
            np.testing.assert_allclose(got[name], expected[name], rtol=1e-12, atol=1e-12,
                                       err_msg=name)


CASES = {
    'paper': {},
    'gust wind': {'wind_model': 'gust'},
    'slow wind': {'wind_model': 'slow'},
    'no motor lag': {'motor_time_constant': 0.0},
    'ideal attitude': {'ideal_attitude': True},
    'no ground': {'ground_contact': False},
    'all switches': {'motor_time_constant': 0.0, 'ideal_attitude': True,
                     'ground_contact': False},
    'pid': {'controller': 'pid'},
}


@pytest.mark.parametrize('case', CASES)
def test_compiled_rows_fly_as_the_numpy_reference(case):
    settings = dict(CASES[case])
    mission = mission_with(settings.pop('controller', 'smc'), **settings)
    compiled, states = fly_stepwise(mission, SEEDS, 6.0, 'compiled')   # take-off and w2
    reference, expected = fly_stepwise(mission, SEEDS, 6.0, 'numpy')
    assert states.shape == expected.shape
    live = ~np.isnan(expected)   # dropped rows (none within 6 s) would be NaN in both
    np.testing.assert_array_equal(states[live], expected[live])
    assert_same_results(compiled.results(), reference.results())
    assert np.abs(expected[-1, 0, :3] - expected[-1, 1, :3]).max() > 1e-4   # winds differ


def test_noisy_delayed_rows_fly_as_the_numpy_reference():
    """The odometry noise reaches the compiled PD as the reference's: states equal, tolerance 0."""
    mission = noisy(mission_with())
    compiled, states = fly_stepwise(mission, SEEDS, 6.0, 'compiled')
    reference, expected = fly_stepwise(mission, SEEDS, 6.0, 'numpy')
    np.testing.assert_array_equal(states, expected)
    assert_same_results(compiled.results(), reference.results())
    clean, _ = fly_stepwise(mission_with(), SEEDS, 6.0, 'compiled')
    assert np.abs(clean.state[:, :3] - compiled.state[:, :3]).max() > 1e-4   # noise flew


def test_noisy_delayed_missions_in_stretches_equal_the_batch_step_by_step():
    """Odometry noise drawn a stretch at a time is the noise drawn step by step."""
    mission = noisy(mission_with())
    stepwise, _ = fly_stepwise(mission, SEEDS, 9.0, 'compiled')
    stretches = BatchClosedLoop(mission, SEEDS)
    stretches.run(9.0)
    got, expected = stretches.results(), stepwise.results()
    for name in expected:
        np.testing.assert_array_equal(got[name], expected[name], err_msg=name)


def test_whole_paper_missions_in_stretches_equal_the_numpy_reference():
    mission = MissionConfig.from_file(PAPER_MISSION)
    fast = BatchClosedLoop(mission, SEEDS)
    fast.run(120.0)
    slow = BatchClosedLoop(mission, SEEDS, kernel='numpy')
    slow.run(120.0)
    results = fast.results()
    assert results['completed'].all() and len(set(results['complete_tick'].tolist())) > 1
    assert_same_results(results, slow.results())


def test_a_batch_in_stretches_equals_the_batch_step_by_step():
    mission = mission_with(wind_period_ns=20_000_000)   # wind times between the ticks too
    stepwise, _ = fly_stepwise(mission, SEEDS, 9.0, 'compiled')
    stretches = BatchClosedLoop(mission, SEEDS)
    stretches.run(9.0)
    got, expected = stretches.results(), stepwise.results()
    for name in expected:   # the same kernel either way: tolerance 0
        np.testing.assert_array_equal(got[name], expected[name], err_msg=name)


def test_whole_paper_missions_in_stretches_equal_their_steps_one_by_one():
    """
    The kernel's skipped segments (flight_kernel._account_step) change no bit.

    Flown one step per call, every row's every step computes its distance to every segment;
    in stretches, the kernel skips the segments it proves farther than the active one. The
    whole mission: every corner, detection and the landing. (Its skipped tilts are the same
    in both; the numpy reference above computes every tilt.)
    """
    mission = MissionConfig.from_file(PAPER_MISSION)
    stepwise, _ = fly_stepwise(mission, SEEDS, 120.0, 'compiled')
    stretches = BatchClosedLoop(mission, SEEDS)
    stretches.run(120.0)
    got, expected = stretches.results(), stepwise.results()
    assert expected['completed'].all()
    for name in expected:   # the same kernel either way: tolerance 0
        np.testing.assert_array_equal(got[name], expected[name], err_msg=name)


@pytest.mark.parametrize('delay, measured', [(0, False), (3, False), (70, False), (3, True)])
def test_closed_loop_in_stretches_equals_step_by_step(delay, measured):
    """``run`` cuts its stretches at ticks, wind times, observations and setpoint arrivals."""
    mission = mission_with(wind_period_ns=40_000_000, seed=2)
    if measured:
        mission = noisy(mission)
    stepwise = ClosedLoop(mission, setpoint_delay_steps=delay)
    while stepwise.time_ns <= 3 * 10**9:
        stepwise.step()
    stretches = ClosedLoop(mission, setpoint_delay_steps=delay)
    assert not stretches.run(3.0)
    got, expected = stretches.history.arrays(), stepwise.history.arrays()
    assert got.keys() == expected.keys()
    for name in expected:
        np.testing.assert_array_equal(got[name], expected[name], err_msg=name)


def test_an_unknown_kernel_is_refused():
    with pytest.raises(ValueError, match="kernel: expected one of compiled, numpy, got 'c'"):
        BatchClosedLoop(MissionConfig.from_file(PAPER_MISSION), [0], kernel='c')
