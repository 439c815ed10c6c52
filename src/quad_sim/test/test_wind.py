"""
Tests of the wind models.

The truncated Gaussian (Section 4.1, eq. 3: bounds, variance, determinism, degenerate axes)
and the gust and slow stress models (bounds, seeds, shape).
"""

import dataclasses
import math

import numpy as np
import pytest
from quad_sim.plant_params import PlantConfig
from quad_sim.wind import (GustWind, plant_wind, SLOW_PERIODS_S, SlowWind,
                           truncated_gaussian_variance, TruncatedGaussianWind, WIND_MODELS,
                           WindBatch)
from quad_sim.wind import make_wind as make_wind_model

DRAWS = 40_000

# (bounds low, high, variance Q) per axis. Paper: Table 2 bounds with Section 4.1's Q, +-2 sigma.
PAPER = ([-0.2, -0.2, -0.15], [0.2, 0.2, 0.15], [0.01, 0.01, 0.005625])
# Asymmetric: x and z narrow (uniform proposal), y wide and one-sided-ish (Gaussian proposal).
ASYMMETRIC = ([-0.05, -0.02, 0.0], [0.03, 0.3, 0.1], [0.01, 0.01, 0.01])


def make_wind(case, seed=0) -> TruncatedGaussianWind:
    low, high, variance = (np.array(v) for v in case)
    return TruncatedGaussianWind(low, high, variance, np.random.default_rng(seed))


def draws(case, count=DRAWS, seed=0) -> np.ndarray:
    wind = make_wind(case, seed)
    return np.array([wind.sample() for _ in range(count)])


@pytest.mark.parametrize('case', [PAPER, ASYMMETRIC], ids=['paper', 'asymmetric'])
def test_samples_stay_inside_the_bounds_and_never_sit_on_them(case):
    samples = draws(case)
    low, high = np.array(case[0]), np.array(case[1])
    assert (samples >= low).all() and (samples <= high).all()
    # clipping would pile ~4.6 % of the paper's draws on the bounds; rejection puts none there
    assert not np.isin(samples, np.concatenate([low, high])).any()


@pytest.mark.parametrize('case', [PAPER, ASYMMETRIC], ids=['paper', 'asymmetric'])
def test_sample_variance_matches_the_truncated_normal(case):
    samples = draws(case)
    expected = np.array([truncated_gaussian_variance(math.sqrt(v), a, b)
                         for a, b, v in zip(*case)])
    centred = samples - samples.mean(axis=0)
    variance = (centred ** 2).mean(axis=0)
    # standard error of a sample variance: sqrt((m4 - var^2) / n), from the sample itself;
    # 5 standard errors: a false failure has odds below 1e-6 per axis
    standard_error = np.sqrt(((centred ** 4).mean(axis=0) - variance ** 2) / DRAWS)
    np.testing.assert_array_less(np.abs(variance - expected), 5.0 * standard_error)
    # the truncated variance is not Q: the test can tell them apart
    assert (np.abs(np.array(case[2]) - expected) > 20.0 * standard_error).all()
    # covariance is diagonal: independent axes
    correlation = np.corrcoef(samples.T)
    np.testing.assert_allclose(correlation - np.eye(3), 0.0, atol=5.0 / math.sqrt(DRAWS))


def trapezoid(y: np.ndarray, x: np.ndarray) -> float:
    """
    Integrate samples ``y`` over ``x`` by the trapezoid rule.

    Written out: numpy 2 names it np.trapezoid, numpy 1.26 (Ubuntu 24.04's) np.trapz.
    """
    return float(np.sum((y[1:] + y[:-1]) * np.diff(x)) / 2.0)


@pytest.mark.parametrize('sigma, low, high', [
    (0.1, -0.2, 0.2),       # Table 2 / Section 4.1, x and y
    (0.075, -0.15, 0.15),   # z
    (1.0, -0.3, 2.0),       # asymmetric
    (1.0, 0.5, 1.5),        # an interval without 0 (the formula is general)
    (2.0, -10.0, 10.0),     # wide: nearly sigma^2
    (1.0, -0.01, 0.02),     # narrow: nearly width^2 / 12
])
def test_closed_form_variance_matches_numerical_integration(sigma, low, high):
    x = np.linspace(low, high, 200_001)
    density = np.exp(-0.5 * (x / sigma) ** 2)
    mass = trapezoid(density, x)
    mean = trapezoid(x * density, x) / mass
    variance = trapezoid((x - mean) ** 2 * density, x) / mass
    # trapezoid rule error ~ (width / 2e5)^2 relative: < 1e-9; the closed form's cancellation
    # for the narrow case ~ 1e-16 (sigma / width)^2 = 1e-12
    assert truncated_gaussian_variance(sigma, low, high) == pytest.approx(variance, rel=1e-8)


def test_closed_form_limits():
    assert truncated_gaussian_variance(0.0, -1.0, 1.0) == 0.0
    assert truncated_gaussian_variance(1.0, 0.0, 0.0) == 0.0
    # +-2 sigma, Phi and phi by hand: 1 - 4 phi(2) / (2 Phi(2) - 1) = 0.77374 (5 digits given)
    assert truncated_gaussian_variance(0.1, -0.2, 0.2) == pytest.approx(0.0077374, rel=1e-4)


def test_same_seed_same_sequence_other_seed_other_sequence():
    np.testing.assert_array_equal(draws(PAPER, 100, seed=7), draws(PAPER, 100, seed=7))
    assert not np.array_equal(draws(PAPER, 100, seed=7), draws(PAPER, 100, seed=8))


def test_zero_width_and_zero_variance_axes_give_zero():
    wind = TruncatedGaussianWind(np.array([-0.2, 0.0, -0.15]), np.array([0.2, 0.0, 0.15]),
                                 np.array([0.0, 0.01, 0.005625]), np.random.default_rng(3))
    samples = np.array([wind.sample() for _ in range(1000)])
    np.testing.assert_array_equal(samples[:, :2], 0.0)
    assert np.count_nonzero(samples[:, 2]) == 1000


@pytest.mark.parametrize('low, high, variance, message', [
    ([0.1, -0.2, -0.15], [0.2, 0.2, 0.15], [0.01, 0.01, 0.01], 'force_min <= 0 <= force_max'),
    ([-0.2, -0.2, -0.15], [0.2, -0.5, 0.15], [0.01, 0.01, 0.01],  # max below 0
     'force_min <= 0 <= force_max'),
    ([-0.2, -0.2, -0.15], [0.2, 0.2, 0.15], [0.01, -0.01, 0.01], 'covariance_diag >= 0'),
    ([-0.2, -0.2, -0.15], [0.2, 0.2, 0.15], [0.01, -0.5, 0.01], 'covariance_diag >= 0'),
    ([-0.2, -0.2], [0.2, 0.2], [0.01, 0.01], 'expected 3 finite numbers'),     # two axes
    ([-0.2, -0.2, -0.15, 0.0], [0.2, 0.2, 0.15, 0.0], [0.01] * 4,            # four axes
     'expected 3 finite numbers'),
])
def test_invalid_arguments_raise(low, high, variance, message):
    with pytest.raises(ValueError, match=message):
        TruncatedGaussianWind(np.array(low), np.array(high), np.array(variance),
                              np.random.default_rng(0))


def test_global_random_state_is_refused():
    with pytest.raises(TypeError):
        TruncatedGaussianWind(*(np.array(v) for v in PAPER), rng=np.random)


# --- the stress models (gust, slow) and the factory --------------------------------------

PERIOD = 0.1  # s, the paper config's wind period


def model_draws(model, case, count, seed=0) -> np.ndarray:
    low, high, variance = (np.array(v) for v in case)
    wind = make_wind_model(model, low, high, variance, PERIOD, np.random.default_rng(seed))
    return np.array([wind.sample() for _ in range(count)])


@pytest.mark.parametrize('model', WIND_MODELS)
@pytest.mark.parametrize('case', [PAPER, ASYMMETRIC], ids=['paper', 'asymmetric'])
def test_every_model_stays_inside_the_bounds(model, case):
    low, high = np.array(case[0]), np.array(case[1])
    for seed in range(20):
        samples = model_draws(model, case, 1200, seed)  # 120 s of wind: a long mission
        assert (samples >= low).all() and (samples <= high).all(), (model, seed)


@pytest.mark.parametrize('model', WIND_MODELS)
def test_every_model_is_reproducible_by_seed(model):
    np.testing.assert_array_equal(model_draws(model, PAPER, 600, seed=5),
                                  model_draws(model, PAPER, 600, seed=5))
    assert not np.array_equal(model_draws(model, PAPER, 600, seed=5),
                              model_draws(model, PAPER, 600, seed=6))


def test_plant_wind_uses_the_configured_model_and_seed():
    for model, kind in zip(WIND_MODELS, (TruncatedGaussianWind, GustWind, SlowWind)):
        config = PlantConfig.from_params({'wind_model': model, 'seed': 4})
        wind = plant_wind(config)
        assert isinstance(wind, kind)
        again = plant_wind(config, np.random.default_rng(4))
        np.testing.assert_array_equal([wind.sample() for _ in range(50)],
                                      [again.sample() for _ in range(50)])
    # the gaussian default draws exactly what the paper's model drew before it was selectable
    gaussian = plant_wind(PlantConfig.from_params({'seed': 9}))
    np.testing.assert_array_equal([gaussian.sample() for _ in range(50)], draws(PAPER, 50, 9))


def test_gusts_are_constant_levels_held_ten_seconds():
    samples = model_draws('gust', PAPER, 350)
    hold = 100  # 10 s gusts (module docstring, README) of 0.1 s samples
    levels = samples[::hold]
    for i, level in enumerate(levels):
        held = samples[i * hold:(i + 1) * hold]
        np.testing.assert_array_equal(held, np.broadcast_to(level, held.shape))
    assert len({tuple(level) for level in levels}) == len(levels)  # a new level each time
    # uniform inside the box: over many missions the levels fill it, mean ~ the centre
    firsts = np.array([model_draws('gust', PAPER, 1, seed)[0] for seed in range(2000)])
    half_width = np.array(PAPER[1])
    # uniform on [-a, a]: mean 0 with standard error a / sqrt(3 n); 5 of them
    np.testing.assert_array_less(np.abs(firsts.mean(axis=0)),
                                 5.0 * half_width / np.sqrt(3.0 * len(firsts)))
    assert (np.abs(firsts).max(axis=0) > 0.98 * half_width).all()


def test_slow_wind_is_slow_and_uses_its_range():
    low, high = np.array(PAPER[0]), np.array(PAPER[1])
    radius = 0.5 * (high - low)
    samples = model_draws('slow', PAPER, 1200)
    # |dF/dt| <= r * (1/3) sum 2 pi / P_m: per 0.1 s sample at most that times 0.1 s
    rate_bound = radius * np.mean([2.0 * np.pi / p for p in SLOW_PERIODS_S]) * PERIOD
    steps = np.abs(np.diff(samples, axis=0))
    np.testing.assert_array_less(steps, np.broadcast_to(rate_bound + 1e-15, steps.shape))
    # over two minutes it sweeps a good part of the box, not a constant
    assert (samples.max(axis=0) - samples.min(axis=0) > 0.5 * radius).all()
    # the formula of the module docstring, by hand, at t = 12.3 s
    wind = SlowWind(low, high, PERIOD, np.random.default_rng(3))
    phases = np.random.default_rng(3).uniform(0.0, 2.0 * np.pi, size=(3, 3))
    t = 12.3
    by_hand = [0.5 * (high[i] + low[i]) + radius[i] * np.mean(
        [np.sin(2.0 * np.pi * t / p + phases[i, m]) for m, p in enumerate(SLOW_PERIODS_S)])
        for i in range(3)]
    np.testing.assert_allclose(wind.force_at(t), by_hand, rtol=0, atol=1e-15)


def test_stress_models_on_degenerate_axes_stay_on_them():
    low, high = np.array([-0.2, 0.0, 0.1]), np.array([0.2, 0.0, 0.1])  # y: zero width
    for model in ('gust', 'slow'):
        wind = make_wind_model(model, low, high, np.zeros(3), PERIOD, np.random.default_rng(1))
        samples = np.array([wind.sample() for _ in range(300)])
        np.testing.assert_array_equal(samples[:, 1:], np.tile([0.0, 0.1], (300, 1)))


@pytest.mark.parametrize('name', ['storm', 'breeze'])  # after and before 'gaussian'
def test_unknown_model_raises(name):
    with pytest.raises(ValueError, match='expected one of gaussian, gust, slow'):
        make_wind_model(name, *(np.array(v) for v in PAPER), PERIOD, np.random.default_rng(0))


@pytest.mark.parametrize('period', [0.0, -0.1, math.inf])
def test_a_gust_period_that_is_not_positive_and_finite_raises(period):
    with pytest.raises(ValueError, match='expected a positive period and hold'):
        GustWind(np.array(PAPER[0]), np.array(PAPER[1]), period, np.random.default_rng(0))


def test_a_gust_level_draws_only_the_axes_of_non_zero_width():
    # y of zero width keeps 0 without a draw: 2 uniform draws per level, 3 levels in 201
    # samples of 0.1 s (a new level at 0, 10 and 20 s).
    rng = CountingGenerator(1)
    wind = GustWind(np.array([-0.2, 0.0, -0.15]), np.array([0.2, 0.0, 0.15]), PERIOD, rng)
    for _ in range(201):
        wind.sample()
    assert rng.proposals == ['uniform'] * 6


def test_bad_arguments_raise():
    with pytest.raises(ValueError):
        GustWind(np.array([0.1, 0, 0]), np.array([0.0, 0, 0]), PERIOD, np.random.default_rng(0))
    for period in (0.0, -0.1):
        with pytest.raises(ValueError, match='expected a positive period'):
            SlowWind(np.array(PAPER[0]), np.array(PAPER[1]), period, np.random.default_rng(0))
    with pytest.raises(TypeError):
        GustWind(np.array(PAPER[0]), np.array(PAPER[1]), PERIOD, rng=np.random)


class CountingGenerator(np.random.Generator):
    """A seeded Generator that records which proposal each draw comes from."""

    def __init__(self, seed: int) -> None:
        super().__init__(np.random.PCG64(seed))
        self.proposals: list[str] = []

    def uniform(self, *args, **kwargs):
        self.proposals.append('uniform')
        return super().uniform(*args, **kwargs)

    def normal(self, *args, **kwargs):
        self.proposals.append('normal')
        return super().normal(*args, **kwargs)


@pytest.mark.parametrize('width, proposal', [(0.2, 'uniform'), (0.3, 'normal')])
def test_the_cheaper_proposal_is_drawn_from(width, proposal):
    # sigma = 0.1 N: sigma sqrt(2 pi) = 0.2507 N. A box [-w/2, w/2] narrower than that takes
    # the uniform proposal, a wider one the Gaussian (module docstring).
    half = np.full(3, width / 2)
    rng = CountingGenerator(4)
    wind = TruncatedGaussianWind(-half, half, np.full(3, 0.01), rng)
    for _ in range(20):
        wind.sample()
    assert set(rng.proposals) == {proposal}


def test_a_gust_hold_shorter_than_half_a_period_is_one_sample():
    # round(0.01 s / 0.1 s) = 0 samples, so each gust lasts one sample: a fresh level each time.
    wind = GustWind(np.array(PAPER[0]), np.array(PAPER[1]), PERIOD, np.random.default_rng(2),
                    hold_s=0.01)
    samples = np.array([wind.sample() for _ in range(5)])
    assert len({tuple(sample) for sample in samples}) == 5


@pytest.mark.parametrize('hold_s', [0.0, -0.5])
def test_a_gust_hold_that_is_not_positive_raises(hold_s):
    with pytest.raises(ValueError, match='expected a positive period and hold'):
        GustWind(np.array(PAPER[0]), np.array(PAPER[1]), PERIOD, np.random.default_rng(0),
                 hold_s=hold_s)


def test_slow_wind_of_asymmetric_bounds_by_hand():
    # Periods P = 60, 37, 23 s (README). Bounds [0, -0.2, 0.1] .. [0.2, 0, 0.3] N: centre
    # c = [0.1, -0.1, 0.2], radius r = 0.1 on each axis; F_i(t) = c_i + r_i mean_m
    # sin(2 pi t / P_m + phi_im) (module docstring).
    low, high = np.array([0.0, -0.2, 0.1]), np.array([0.2, 0.0, 0.3])
    wind = SlowWind(low, high, PERIOD, np.random.default_rng(5))
    phases = np.random.default_rng(5).uniform(0.0, 2.0 * np.pi, size=(3, 3))
    t = 7.0
    by_hand = np.array([0.1, -0.1, 0.2]) + 0.1 * np.array([np.mean(
        [np.sin(2.0 * np.pi * t / p + phases[i, m]) for m, p in enumerate((60.0, 37.0, 23.0))])
        for i in range(3)])
    # 1e-15 N: the centre and radius of 0.1-scale bounds, each rounded once
    np.testing.assert_allclose(wind.force_at(t), by_hand, rtol=0, atol=1e-15)


def test_an_axis_with_nothing_to_draw_takes_no_draw():
    # y of zero width (0 <= F_y <= 0) and y of zero variance both give F_y = 0 without touching
    # the generator, so x and z get the same draws of the same seed.
    zero_width = TruncatedGaussianWind(np.array([-0.2, 0.0, -0.15]), np.array([0.2, 0.0, 0.15]),
                                       np.array(PAPER[2]), np.random.default_rng(6))
    zero_variance = TruncatedGaussianWind(np.array(PAPER[0]), np.array(PAPER[1]),
                                          np.array([0.01, 0.0, 0.005625]),
                                          np.random.default_rng(6))
    np.testing.assert_array_equal([zero_width.sample() for _ in range(20)],
                                  [zero_variance.sample() for _ in range(20)])


@pytest.mark.parametrize('parts, kind', [(['gauss', 'ian'], TruncatedGaussianWind),
                                         (['gu', 'st'], GustWind), (['sl', 'ow'], SlowWind)])
def test_the_model_is_chosen_by_name_not_by_identity(parts, kind):
    # A name read from a parameter file is a new string object, not the interned literal.
    wind = make_wind_model(''.join(parts), *(np.array(v) for v in PAPER), PERIOD,
                           np.random.default_rng(0))
    assert isinstance(wind, kind)


def test_truncated_variance_of_equal_bounds_that_are_not_the_same_object_is_zero():
    low, high = float('0.05'), float(np.float64(0.05))  # equal values, two float objects
    assert low == high and low is not high
    assert truncated_gaussian_variance(0.1, low, high) == 0.0


def test_plant_gusts_are_held_for_the_configured_wind_period():
    # wind_period 0.2 s: a 10 s gust is round(10 / 0.2) = 50 samples of the plant's wind.
    wind = plant_wind(PlantConfig.from_params({'wind_model': 'gust', 'wind_period': 0.2,
                                               'seed': 4}))
    samples = np.array([wind.sample() for _ in range(51)])
    np.testing.assert_array_equal(samples[:50], np.broadcast_to(samples[0], (50, 3)))
    assert not np.array_equal(samples[50], samples[0])


def test_slow_wind_samples_from_t_0_by_hand():
    # The n-th sample is F(n T) with n from 0: at t = 0, F_i = c_i + r_i mean_m sin(phi_im),
    # here c = 0 and r = the Table 2 bound (symmetric box).
    wind = SlowWind(np.array(PAPER[0]), np.array(PAPER[1]), PERIOD, np.random.default_rng(8))
    phases = np.random.default_rng(8).uniform(0.0, 2.0 * np.pi, size=(3, 3))
    # 1e-16 N: the mean of three sines times a 0.2 N radius, a few roundings
    np.testing.assert_allclose(wind.sample(), np.array(PAPER[1]) * np.sin(phases).mean(axis=1),
                               rtol=0, atol=1e-16)


def repeated_samples(make, count: int) -> np.ndarray:
    wind = make(np.random.default_rng(9))
    return np.array([wind.sample() for _ in range(count)])


@pytest.mark.parametrize('covariance', [
    (0.01, 0.01, 0.005625),   # the paper's Q: every axis takes the normal proposal
    (1.0, 1.0, 1.0),          # wide Q: every axis takes the uniform proposal
    (0.01, 1.0, 0.0),         # normal, uniform and a zero axis: the scalar draws
])
def test_gaussian_draws_in_blocks_equal_the_draws_one_by_one(covariance):
    def make(rng):
        return TruncatedGaussianWind(np.array(PAPER[0]), np.array(PAPER[1]),
                                     np.array(covariance), rng)

    expected = repeated_samples(make, 400)
    wind = make(np.random.default_rng(9))
    got = np.vstack([wind.sample_many(7) for _ in range(40)] + [wind.sample_many(1)]
                    + [wind.sample()[None] for _ in range(119)])
    np.testing.assert_array_equal(got, expected)   # the same stream: tolerance 0


@pytest.mark.parametrize('model', ['gust', 'slow'])
def test_stress_winds_in_blocks_equal_the_draws_one_by_one(model):
    def make(rng):
        return make_wind_model(model, np.array(PAPER[0]), np.array(PAPER[1]), np.zeros(3),
                               PERIOD, rng)

    wind = make(np.random.default_rng(9))
    got = np.vstack([wind.sample_many(30) for _ in range(10)])
    np.testing.assert_array_equal(got, repeated_samples(make, 300))


def test_a_wind_batch_hands_each_mission_its_own_stream():
    config = PlantConfig.from_params({})
    batch = WindBatch(config, [4, 7, 9], chunk=5)
    singles = [plant_wind(dataclasses.replace(config, seed=seed)) for seed in (4, 7, 9)]
    expected = [[], [], []]
    got = [[], [], []]
    for n in range(23):
        rows = np.array([0, 2]) if n % 3 else np.array([0, 1, 2])   # row 1 skips some periods
        for row, force in zip(rows, batch.sample(rows)):
            got[row].append(force)
            expected[row].append(singles[row].sample())
    batch.keep(np.array([2]))
    got[2].append(batch.sample(np.array([0]))[0])
    expected[2].append(singles[2].sample())
    for row in range(3):
        np.testing.assert_array_equal(got[row], expected[row])
