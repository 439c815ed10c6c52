"""
The band of the measured s_k under measurement noise (docs/noise_bound.md), on eq. 6.

The paper's mission flown on the ideal model (eq. 6, Assumption 1) by the guidance core,
the law reading x_hat_k = x_k + n_k and switching waypoints on the measured position
(eq. 19); the disturbance and the noise each from their own seeded generator.
"""

import numpy as np
import pytest
from smc_guidance.guidance_law import SmcGuidance
from smc_guidance.guidance_params import GuidanceConfig
from smc_guidance.noise_band import (
    gaussian_measured_band, measured_band, measured_noise_std, true_band,
    union_bound_multiplier)
from smc_guidance.sliding_mode import reaching_reference, reference_state, SIGMA, sliding_variable

PAPER = GuidanceConfig.from_params({})
WAYPOINTS = np.array([[0.0, 0, 3], [3, 0, 3], [3, 3, 3], [6, 3, 3], [6, 3, 0]])  # m, Sec. 4.2
RADIUS = 0.5      # m, lambda (Table 2)
TICKS = 500       # 50 s: the mission (about 33 s) and its final hover
POSITION_STD = np.array([0.01, 0.01, 0.02])   # m: motion capture to RTK GNSS
VELOCITY_STD = np.array([0.02, 0.02, 0.03])   # m/s
# 1e-12 m: a few ulps of the O(1) m quantities summed in eqs. 6, 12 and 23.
EXACT = 1e-12


def fly(noise, disturbance, ticks=TICKS):
    """
    Fly the mission on eq. 6 and return each tick's terms of N2 and N3, and delta_d.

    Per tick k: s_hat_{k+1}, s_{k+1}, s_bar_{k+1} of tick k's phase, d_k - d_0 and the noise
    n_k, n_{k+1} the law read (each (ticks, 3) or (ticks, 6)). ``noise(k)`` -> n_k (6,)
    [position m, velocity m/s]; ``disturbance(k)`` -> F^d_k (N).
    """
    guidance = SmcGuidance(PAPER)
    model, bounds, tau = guidance.model, guidance.bounds, PAPER.convergence_steps
    x, j = np.zeros(6), 0
    n_k = noise(0)
    out = {name: [] for name in ('s_hat', 's_true', 's_bar', 'd', 'n_k', 'n_next')}
    for k in range(ticks):
        measured = x + n_k
        if j < len(WAYPOINTS) - 1 and np.linalg.norm(measured[:3] - WAYPOINTS[j]) <= RADIUS:
            j += 1                                             # eq. 19 on the measurement
        command = guidance.update(k, measured[:3], measured[3:], WAYPOINTS[j])
        phase = guidance.phases[-1]                            # tick k's reaching phase
        f_k = model.B @ disturbance(k) / PAPER.mass            # eq. 11
        x = model.step(x, command.control_input, f_k)          # eq. 6, Assumption 1
        n_next = noise(k + 1)
        x_ref = reference_state(phase.waypoint)
        out['s_hat'].append(sliding_variable(x + n_next, x_ref))
        out['s_true'].append(sliding_variable(x, x_ref))
        out['s_bar'].append(reaching_reference(k + 1, phase.k_start, phase.s_0, tau))
        out['d'].append(SIGMA.T @ f_k - bounds.d_0)            # eqs. 13, 17
        out['n_k'].append(n_k)
        out['n_next'].append(n_next)
        n_k = n_next
    assert j == len(WAYPOINTS) - 1, 'the mission must reach its last waypoint'
    return {name: np.array(v) for name, v in out.items()}, bounds.delta_d


def gaussian_noise(rng):
    return lambda k: rng.normal(0.0, np.concatenate([POSITION_STD, VELOCITY_STD]))


def uniform_noise(rng, a, b):
    bound = np.concatenate([a, b])
    return lambda k: rng.uniform(-bound, bound)


def uniform_wind(rng):
    return lambda k: rng.uniform(PAPER.disturbance_force_min, PAPER.disturbance_force_max)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_measured_s_obeys_the_derived_recursion_at_every_tick(seed):
    """N2 and N3: the noise terms of the true and the measured s_{k+1}, exactly."""
    noise_rng, wind_rng = np.random.default_rng([seed, 1]), np.random.default_rng([seed, 2])
    run, _ = fly(gaussian_noise(noise_rng), uniform_wind(wind_rng))
    t = PAPER.sampling_time
    n_p, n_v = run['n_k'][:, :3], run['n_k'][:, 3:]
    n_p1, n_v1 = run['n_next'][:, :3], run['n_next'][:, 3:]
    true_term = -n_p - (1.0 + t) * n_v
    np.testing.assert_allclose(run['s_true'] - run['s_bar'], run['d'] + true_term,
                               rtol=0, atol=EXACT)
    np.testing.assert_allclose(run['s_hat'] - run['s_bar'], run['d'] + true_term + n_p1 + n_v1,
                               rtol=0, atol=EXACT)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_gaussian_noise_keeps_measured_s_in_the_derived_band_on_every_tick(seed):
    """
    Check N8: with Gaussian noise every tick stays in delta_d + c sigma_e.

    c is the union bound's multiplier for a miss probability of 1e-3 over the run (so a seed
    outside it has odds <= 1e-3).
    """
    noise_rng, wind_rng = np.random.default_rng([seed, 1]), np.random.default_rng([seed, 2])
    run, delta_d = fly(gaussian_noise(noise_rng), uniform_wind(wind_rng))
    band = gaussian_measured_band(delta_d, PAPER.sampling_time, POSITION_STD, VELOCITY_STD,
                                  TICKS, 1e-3)
    deviation = np.abs(run['s_hat'] - run['s_bar'])
    assert np.all(deviation <= band), deviation.max(axis=0) / band
    # The noise-free band delta_d does not hold for the measured s: the noise term is needed.
    assert np.any(deviation > delta_d)


def test_gaussian_noise_term_has_the_derived_standard_deviation():
    """N6 on the sample of e_k = (s_hat - s_bar) - (d_k - d_0) over long hovers."""
    noise_rng, wind_rng = np.random.default_rng([7, 1]), np.random.default_rng([7, 2])
    run, _ = fly(gaussian_noise(noise_rng), uniform_wind(wind_rng), 20000)
    e = run['s_hat'] - run['s_bar'] - run['d']
    expected = measured_noise_std(PAPER.sampling_time, POSITION_STD, VELOCITY_STD)
    # 2.5 %: e_k and e_{k+1} share n_{k+1} (lag-1 correlation -0.50), so the sample std of
    # 20000 ticks has a relative error of sqrt(0.75 / 20000) = 0.6 %; 2.5 % is 4 of those,
    # and below the 3.6-4.1 % by which dropping the (1 + T)^2 on n_v,k would miss.
    np.testing.assert_allclose(e.std(axis=0), expected, rtol=0.025)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_bounded_noise_keeps_measured_and_true_s_in_the_derived_bands(seed):
    """N4 and N5 for noise uniform in |n_p| <= a, |n_v| <= b: a guarantee, tick by tick."""
    a, b = 3.0 * POSITION_STD, 3.0 * VELOCITY_STD
    noise_rng, wind_rng = np.random.default_rng([seed, 1]), np.random.default_rng([seed, 2])
    run, delta_d = fly(uniform_noise(noise_rng, a, b), uniform_wind(wind_rng))
    t = PAPER.sampling_time
    # EXACT: the bound is sharp, so a tick may reach it up to rounding.
    assert np.all(np.abs(run['s_hat'] - run['s_bar']) <= measured_band(delta_d, t, a, b) + EXACT)
    assert np.all(np.abs(run['s_true'] - run['s_bar']) <= true_band(delta_d, t, a, b) + EXACT)


def test_bounded_noise_band_is_reached_by_alternating_noise_and_wind():
    """N4 is sharp: n_k = (-1)^k [a; b] with F^d alternating between its bounds reaches it."""
    a, b = 3.0 * POSITION_STD, 3.0 * VELOCITY_STD
    f_min, f_max = PAPER.disturbance_force_min, PAPER.disturbance_force_max
    run, delta_d = fly(lambda k: (-1.0) ** k * np.concatenate([a, b]),
                       lambda k: f_max if k % 2 else f_min)
    band = measured_band(delta_d, PAPER.sampling_time, a, b)
    np.testing.assert_allclose(np.abs(run['s_hat'] - run['s_bar']), np.tile(band, (TICKS, 1)),
                               rtol=0, atol=EXACT)


def test_union_bound_multiplier_known_values():
    # One draw at miss probability 0.05: the two-sided 95 % quantile 1.95996 (tables).
    assert union_bound_multiplier(1, 1, 0.05) == pytest.approx(1.959964, abs=1e-6)
    # 500 ticks x 3 axes at 1e-3: erfc(c / sqrt 2) = 1e-3 / 1500, c = 4.9708 (R's qnorm).
    assert union_bound_multiplier(500, 3, 1e-3) == pytest.approx(4.9708, abs=1e-4)
    with pytest.raises(ValueError, match='miss_probability'):
        union_bound_multiplier(10, 3, 0.0)
