"""
The band of s_k when the law reads a noisy state (docs/noise_bound.md, from eqs. 6-23).

On the ideal model (eq. 6, Assumption 1) the law of eq. 23 fed the measured state
x_hat_k = x_k + n_k, n_k = [n_p; n_v] (position m, velocity m/s, per axis), gives per axis i

    s_hat_{k+1} - s_bar_{k+1} = (d_k - d_0) + e_k,
    e_k = n_p,{k+1} + n_v,{k+1} - n_p,k - (1 + T) n_v,k            (docs/noise_bound.md, N3)

for the measured s_hat = sigma^T (x_hat - x_bar), and s_{k+1} - s_bar_{k+1} = (d_k - d_0)
- n_p,k - (1 + T) n_v,k for the true one (N2). The law is deadbeat in s (eq. 20 sets s_{k+1},
no memory of earlier ticks), so the noise adds to the band a per-tick term that neither
accumulates nor depends on tau; T enters only through (1 + T), sigma^T A = [I (1 + T) I].

Units: delta_d, bounds and standard deviations in m (positions) and m/s (velocities), T in s;
every function broadcasts over per-axis arrays (3,).
"""

from __future__ import annotations

from statistics import NormalDist

import numpy as np


def measured_band(delta_d: np.ndarray, sampling_time: float, position_bound: np.ndarray,
                  velocity_bound: np.ndarray) -> np.ndarray:
    """
    Return the half-width (m) of the measured band for |n_p| <= a, |n_v| <= b (N4).

    |s_hat_{k+1} - s_bar_{k+1}| <= delta_d + 2 a + (2 + T) b, the worst case of N3: reached
    by noise alternating in sign from tick to tick with d_k alternating between d_min and
    d_max (sharp).
    """
    a, b = np.asarray(position_bound, dtype=float), np.asarray(velocity_bound, dtype=float)
    return np.asarray(delta_d, dtype=float) + 2.0 * a + (2.0 + sampling_time) * b


def true_band(delta_d: np.ndarray, sampling_time: float, position_bound: np.ndarray,
              velocity_bound: np.ndarray) -> np.ndarray:
    """
    Return the half-width (m) of the true state's band for the bounds of N4 (N5).

    |s_{k+1} - s_bar_{k+1}| <= delta_d + a + (1 + T) b: only the noise the law read at tick
    k reaches the vehicle.
    """
    a, b = np.asarray(position_bound, dtype=float), np.asarray(velocity_bound, dtype=float)
    return np.asarray(delta_d, dtype=float) + a + (1.0 + sampling_time) * b


def measured_noise_std(sampling_time: float, position_std: np.ndarray,
                       velocity_std: np.ndarray) -> np.ndarray:
    """
    Return the standard deviation (m) of e_k of N3 for white zero-mean noise (N6).

    sigma_e = sqrt(2 sigma_p^2 + (1 + (1 + T)^2) sigma_v^2), the four noise draws being
    independent.
    """
    sp, sv = np.asarray(position_std, dtype=float), np.asarray(velocity_std, dtype=float)
    return np.sqrt(2.0 * sp * sp + (1.0 + (1.0 + sampling_time) ** 2) * sv * sv)


def union_bound_multiplier(ticks: int, axes: int = 3, miss_probability: float = 1e-3) -> float:
    """
    Return the multiplier c of the union bound over ``ticks`` x ``axes`` (N7).

    P(any |e_k^i| > c sigma_e) <= ``miss_probability``: a Gaussian e_k^i exceeds c sigma_e
    with probability erfc(c / sqrt 2); the union bound over the ticks and axes needs no
    independence between them (e_k and e_{k+1} share n_{k+1}).
    """
    if ticks < 1 or axes < 1 or not 0.0 < miss_probability < 1.0:
        raise ValueError(f'ticks, axes: expected >= 1, miss_probability in (0, 1); got '
                         f'{ticks}, {axes}, {miss_probability}')
    return NormalDist().inv_cdf(1.0 - miss_probability / (2.0 * ticks * axes))


def gaussian_measured_band(delta_d: np.ndarray, sampling_time: float,
                           position_std: np.ndarray, velocity_std: np.ndarray, ticks: int,
                           miss_probability: float = 1e-3) -> np.ndarray:
    """
    Return the half-width (m) of the measured band under Gaussian noise (N8).

    |s_hat_{k+1} - s_bar_{k+1}| stays within it on every one of ``ticks`` ticks and 3 axes
    with probability >= 1 - ``miss_probability``: delta_d + c sigma_e, sigma_e of N6 and c
    of the union bound (N7); |d_k - d_0| <= delta_d holds always (eq. 14), the Gaussian part
    with that probability.
    """
    c = union_bound_multiplier(ticks, 3, miss_probability)
    return (np.asarray(delta_d, dtype=float)
            + c * measured_noise_std(sampling_time, position_std, velocity_std))
