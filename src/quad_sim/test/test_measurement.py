"""
The measurement model (quad_sim.measurement): noise, Gauss-Markov bias, delay, odometry noise.

Expected values are derived from the definitions in the module docstring with the sources'
own generators (``SeedSequence(seed, spawn_key=(id,))``), independently of the model's
buffering; the statistics use many seeds at once (N rows) and bounds of several standard
errors.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from quad_common.params import ConfigError
from quad_common.rotations import quat_multiply
from quad_sim.measurement import (NormalStreams, OdometryNoise, perturbed_attitude,
                                  perturbed_attitudes, read_odometry, source_generator,
                                  SOURCE_IDS, StateMeasurement)
from quad_sim.measurement_params import MEASUREMENT_PARAMS, MeasurementConfig

PERIOD_NS = 100_000_000   # dt = 0.1 s, the paper's observation period
ZERO4 = np.zeros((1, 4))
ZERO3 = np.zeros((1, 3))


def test_every_option_defaults_to_off():
    config = MeasurementConfig.from_params({})
    assert config == MeasurementConfig()
    assert not config.observation_on and not config.odometry_on
    names = {spec.name for spec in MEASUREMENT_PARAMS}
    assert len(names) == len(MEASUREMENT_PARAMS) == 9
    assert all(spec.unit and spec.description and spec.source == 'ours'
               for spec in MEASUREMENT_PARAMS)


@pytest.mark.parametrize('overrides, parameter', [
    ({'position_noise_std': [0.01, -0.01, 0.0]}, 'position_noise_std'),
    ({'position_noise_std': [0.01, 0.01]}, 'position_noise_std'),
    ({'velocity_noise_std': [0.0, math.inf, 0.0]}, 'velocity_noise_std'),
    ({'position_bias_std': [0.0, 0.0, 1000.0]}, 'position_bias_std'),
    ({'position_bias_time_constant': 0.0}, 'position_bias_time_constant'),
    ({'velocity_bias_time_constant': -1.0}, 'velocity_bias_time_constant'),
    ({'measurement_delay': -1}, 'measurement_delay'),
    ({'measurement_delay': 1.5}, 'measurement_delay'),
    ({'attitude_noise_std': [0.6, 0.0, 0.0]}, 'attitude_noise_std'),   # not small: > 0.5 rad
    ({'body_rate_noise_std': 'high'}, 'body_rate_noise_std'),
])
def test_bad_values_name_the_parameter_on_one_line(overrides, parameter):
    with pytest.raises(ConfigError) as err:
        MeasurementConfig.from_params(overrides)
    assert re.fullmatch(rf'quad_sim_node\.{parameter}: expected .+, got .+', str(err.value)), \
        str(err.value)   # one line: '.' matches no newline


def test_all_off_passes_the_true_state_through_untouched():
    model = StateMeasurement(MeasurementConfig(), PERIOD_NS, [3])
    position, velocity = np.array([[1.0, 2.0, 3.0]]), np.array([[0.1, 0.2, 0.3]])
    observed = model.observe(position, velocity, ZERO4, ZERO3)
    assert observed[0] is position and observed[1] is velocity


def test_white_noise_is_std_times_its_sources_normal_draws():
    config = MeasurementConfig(position_noise_std=(0.01, 0.0, 0.02),
                               velocity_noise_std=(0.0, 0.03, 0.0))
    model = StateMeasurement(config, PERIOD_NS, [7])
    draws_p = source_generator(7, 'position_noise').standard_normal((5, 3))
    draws_v = source_generator(7, 'velocity_noise').standard_normal((5, 3))
    for n in range(5):
        position, velocity = np.full((1, 3), float(n)), np.full((1, 3), -float(n))
        p, v, _, _ = model.observe(position, velocity, ZERO4, ZERO3)
        np.testing.assert_array_equal(p[0], n + np.array([0.01, 0.0, 0.02]) * draws_p[n])
        np.testing.assert_array_equal(v[0], -n + np.array([0.0, 0.03, 0.0]) * draws_v[n])


def test_gauss_markov_bias_is_the_exact_discretisation():
    """b_0 = sigma w_0, b_{n+1} = exp(-dt/tc) b_n + sqrt(1 - exp(-2 dt/tc)) sigma w_{n+1}."""
    sigma, tc, dt = np.array([0.5, 0.2, 1.0]), 2.0, 0.1
    model = StateMeasurement(MeasurementConfig(position_bias_std=tuple(sigma),
                                               position_bias_time_constant=tc),
                             PERIOD_NS, [11])
    w = source_generator(11, 'position_bias').standard_normal((4, 3))
    a = math.exp(-dt / tc)                         # 0.951229...
    drive = math.sqrt(1.0 - math.exp(-2.0 * dt / tc))   # 0.308441...
    bias = sigma * w[0]
    for n in range(4):
        if n:
            bias = a * bias + drive * sigma * w[n]
        p = model.observe(np.zeros((1, 3)), np.zeros((1, 3)), ZERO4, ZERO3)[0][0]
        np.testing.assert_allclose(p, bias, rtol=1e-15, atol=0)   # expm1 vs 1 - exp: 1 ulp


def test_gauss_markov_bias_is_stationary_with_its_correlation():
    """Over 4000 seeds: std sigma at every observation, correlation exp(-n dt / tc)."""
    sigma, tc = 0.3, 0.5
    seeds = list(range(4000))
    model = StateMeasurement(MeasurementConfig(velocity_bias_std=(sigma, sigma, sigma),
                                               velocity_bias_time_constant=tc),
                             PERIOD_NS, seeds)
    zeros = np.zeros((len(seeds), 3))
    bias = np.array([model.observe(zeros, zeros, zeros, zeros)[1] for _ in range(11)])
    std = bias.std(axis=(1, 2))
    # 12000 draws: the sample std's standard error is sigma / sqrt(2 * 12000) = 0.0019
    np.testing.assert_allclose(std, sigma, atol=5 * sigma / math.sqrt(24000))
    correlation = np.mean(bias[0] * bias[10]) / sigma ** 2
    # exp(-1 s / 0.5 s) = 0.135; standard error about 1 / sqrt(12000) = 0.009
    assert abs(correlation - math.exp(-2.0)) < 0.05, correlation


def test_delay_publishes_the_measurement_of_observation_n_minus_d():
    model = StateMeasurement(MeasurementConfig(delay=2), PERIOD_NS, [0])
    published = [model.observe(np.full((1, 3), n), np.full((1, 3), -n), np.full((1, 4), n),
                               np.full((1, 3), 10 * n))
                 for n in range(6)]
    assert [p[0][0, 0] for p in published] == [0, 0, 0, 1, 2, 3]   # max(n - 2, 0)
    assert [p[1][0, 0] for p in published] == [0, 0, 0, -1, -2, -3]
    assert [p[2][0, 3] for p in published] == [0, 0, 0, 1, 2, 3]   # the pose as a whole
    assert [p[3][0, 2] for p in published] == [0, 0, 0, 10, 20, 30]


def test_a_delayed_measurement_is_kept_as_it_was_taken():
    model = StateMeasurement(MeasurementConfig(delay=1), PERIOD_NS, [0])
    state = np.ones((1, 3))
    model.observe(state, state, ZERO4, ZERO3)
    state[:] = 2.0   # a caller integrating its state in place
    assert model.observe(state, state, ZERO4, ZERO3)[0][0, 0] == 1.0


def test_streams_give_the_same_numbers_however_the_draws_are_grouped():
    seeds = [4, 5]
    one_by_one = NormalStreams(seeds, 'attitude_noise', chunk=4)
    grouped = NormalStreams(seeds, 'attitude_noise', chunk=4)
    singles = np.concatenate([one_by_one.take(np.arange(2), 1) for _ in range(23)], axis=1)
    blocks = np.concatenate([grouped.take(np.arange(2), count) for count in (3, 9, 1, 10)],
                            axis=1)   # 9 and 10 widen the buffer past its chunk of 4
    np.testing.assert_array_equal(singles, blocks)
    np.testing.assert_array_equal(singles[1], source_generator(5, 'attitude_noise')
                                  .standard_normal((23, 3)))


def test_rows_dropped_keep_the_others_streams():
    streams = NormalStreams([1, 2, 3], 'body_rate_noise', chunk=2)
    first = streams.take(np.arange(3), 3)
    streams.keep(np.array([2, 0]))
    later = streams.take(np.arange(2), 2)
    for row, seed in ((0, 3), (1, 1)):
        expected = source_generator(seed, 'body_rate_noise').standard_normal((5, 3))
        np.testing.assert_array_equal(np.concatenate([first[[2, 0][row]], later[row]]),
                                      expected)


def test_sources_are_independent_of_each_other_and_of_the_wind():
    ids = list(SOURCE_IDS.values())
    assert len(set(ids)) == len(ids) and 0 not in ids
    wind = np.random.default_rng(3).standard_normal(6)
    draws = [source_generator(3, name).standard_normal(6) for name in SOURCE_IDS]
    for d in draws:
        assert not np.array_equal(d, wind)
    assert len({d.tobytes() for d in draws}) == len(draws)
    # one source on or off leaves another's draws as they are
    alone = StateMeasurement(MeasurementConfig(position_noise_std=(0.1, 0.1, 0.1)),
                             PERIOD_NS, [3])
    both = StateMeasurement(MeasurementConfig(position_noise_std=(0.1, 0.1, 0.1),
                                              velocity_noise_std=(1.0, 1.0, 1.0)),
                            PERIOD_NS, [3])
    zeros = np.zeros((1, 3))
    for _ in range(3):
        np.testing.assert_array_equal(alone.observe(zeros, zeros, ZERO4, ZERO3)[0],
                                      both.observe(zeros, zeros, ZERO4, ZERO3)[0])


def test_a_small_rotation_about_body_x_turns_the_attitude_by_its_gibbs_angle():
    """Rotation vector [a, 0, 0] on identity: [sin(b/2), 0, 0, cos(b/2)], b = 2 atan(a/2)."""
    a = 0.1
    out = np.empty(4)
    perturbed_attitude(np.array([0.0, 0.0, 0.0, 1.0]), np.array([a, 0.0, 0.0]), out)
    b = 2.0 * math.atan(a / 2.0)   # 0.099917: a to third order (a - a^3 / 12)
    np.testing.assert_allclose(out, [math.sin(b / 2), 0.0, 0.0, math.cos(b / 2)],
                               rtol=0, atol=1e-16)


def test_the_rotation_is_applied_in_body_axes_and_keeps_unit_norm():
    rng = np.random.default_rng(0)
    q = rng.standard_normal((50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    theta = 0.05 * rng.standard_normal((50, 3))
    g = 0.5 * theta
    norm = np.sqrt(1.0 + (g * g).sum(axis=1, keepdims=True))
    dq = np.concatenate([g, np.ones((50, 1))], axis=1) / norm
    got = perturbed_attitudes(q, theta)
    # 1e-15: the same product in another order of operations (quat_multiply), rounding only
    np.testing.assert_allclose(got, quat_multiply(q, dq), rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, rtol=0, atol=1e-15)


def test_odometry_noise_per_row_and_step_and_its_reading():
    config = MeasurementConfig(attitude_noise_std=(0.01, 0.02, 0.0),
                               body_rate_noise_std=(0.1, 0.0, 0.3))
    noise = OdometryNoise(config, [8, 9])
    drawn = noise.draw(np.array([3, 1]))
    assert drawn.shape == (2, 3, 6)
    assert (drawn[1, 1:] == 0.0).all()    # row 1 flew one step: nothing drawn past it
    more = noise.draw(np.array([1, 2]))
    for row, seed, steps in ((0, 8, [drawn[0], more[0, :1]]), (1, 9, [drawn[1, :1], more[1]])):
        got = np.concatenate(steps)
        attitude = source_generator(seed, 'attitude_noise').standard_normal((len(got), 3))
        rates = source_generator(seed, 'body_rate_noise').standard_normal((len(got), 3))
        np.testing.assert_array_equal(got[:, :3], np.array([0.01, 0.02, 0.0]) * attitude)
        np.testing.assert_array_equal(got[:, 3:], np.array([0.1, 0.0, 0.3]) * rates)
    q, rates = read_odometry(np.array([[0.0, 0.0, 0.0, 1.0]]), np.array([[1.0, 2.0, 3.0]]),
                             drawn[0, :1])
    np.testing.assert_array_equal(rates[0], [1.0, 2.0, 3.0] + drawn[0, 0, 3:])
    expected = np.empty(4)
    perturbed_attitude(np.array([0.0, 0.0, 0.0, 1.0]), drawn[0, 0, :3], expected)
    np.testing.assert_array_equal(q[0], expected)
