"""Truncated Gaussian wind (Section 4.1, eq. 3): bounds, variance, determinism, degenerate axes."""

import math

import numpy as np
import pytest

from quad_sim.wind import TruncatedGaussianWind, truncated_gaussian_variance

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
    mass = np.trapezoid(density, x)
    mean = np.trapezoid(x * density, x) / mass
    variance = np.trapezoid((x - mean) ** 2 * density, x) / mass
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


@pytest.mark.parametrize('low, high, variance', [
    ([0.1, -0.2, -0.15], [0.2, 0.2, 0.15], [0.01, 0.01, 0.01]),   # 0 not inside
    ([-0.2, -0.2, -0.15], [0.2, 0.2, 0.15], [0.01, -0.01, 0.01]),  # negative variance
    ([-0.2, -0.2], [0.2, 0.2], [0.01, 0.01]),                      # wrong length
])
def test_invalid_arguments_raise(low, high, variance):
    with pytest.raises(ValueError):
        TruncatedGaussianWind(np.array(low), np.array(high), np.array(variance),
                              np.random.default_rng(0))


def test_global_random_state_is_refused():
    with pytest.raises(TypeError):
        TruncatedGaussianWind(*(np.array(v) for v in PAPER), rng=np.random)
