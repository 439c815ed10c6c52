"""
The band claim of Section 4.2 under every wind model inside the bounds (issue: item 4).

On the design model (eq. 6, Assumption 1: thrust = command) the reaching law (eq. 20) gives
s_{k+1} = s_bar_{k+1} + d_k - d_0 exactly, so once s_bar^i = 0, |s^i| <= delta_d^i for ANY
disturbance inside the bounds of eq. 3, not only Section 4.1's Gaussian noise. Checked here
on 200 missions at once (the batched guidance), each with its own draw of the paper's
gaussian wind, the constant gusts, the slowly varying wind, and a worst case that jumps
between the corners of the box; and shown to break with the wind scaled past the bounds.
"""

from __future__ import annotations

import numpy as np
import pytest
from quad_common.vectors import matvec_last
from quad_sim.wind import make_wind
from smc_guidance.guidance_law import SmcGuidance, SmcGuidanceBatch
from smc_guidance.guidance_params import GuidanceConfig
from smc_guidance.sliding_mode import reaching_reference, reference_state, SIGMA, sliding_variable

PAPER = GuidanceConfig.from_params({})
F_MIN, F_MAX = PAPER.disturbance_force_min, PAPER.disturbance_force_max
Q = np.array([0.01, 0.01, 0.005625])  # N^2, Section 4.1
MISSIONS = 200
WAYPOINT = np.array([3.0, -2.0, 3.0])  # m, from rest at O: s_0 = [-3, 2, -3]


class CornerWind:
    """Worst case inside the bounds: every axis at F_min or F_max, switching at random."""

    def __init__(self, low: np.ndarray, high: np.ndarray, rng: np.random.Generator) -> None:
        self.low, self.high, self.rng = low, high, rng

    def sample(self) -> np.ndarray:
        return np.where(self.rng.random(3) < 0.5, self.low, self.high)


def winds(model: str, scale: float = 1.0) -> list:
    low, high = scale * F_MIN, scale * F_MAX
    if model == 'corners':
        return [CornerWind(low, high, np.random.default_rng(i)) for i in range(MISSIONS)]
    return [make_wind(model, low, high, scale * scale * Q, PAPER.sampling_time,
                      np.random.default_rng(i)) for i in range(MISSIONS)]


def fly_ideal(wind_models: list, ticks: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 6 under the batched SMC; returns s_{k+1}, s_bar_{k+1} + d_k - d_0 and F^d per tick."""
    guidance = SmcGuidanceBatch(PAPER, len(wind_models))
    model, bounds = guidance.model, guidance.bounds
    x = np.zeros((len(wind_models), 6))
    waypoints = np.tile(WAYPOINT, (len(wind_models), 1))
    s_next, predicted, forces = [], [], []
    for k in range(ticks):
        command = guidance.update(k, x[:, :3], x[:, 3:], waypoints)
        force = np.array([w.sample() for w in wind_models])   # F_G^d, held over the tick
        f_k = matvec_last(model.B, force) / PAPER.mass        # eq. 11
        d_k = matvec_last(SIGMA.T, f_k)                       # eq. 13
        x = model.step(x, command.control_input, f_k)         # eq. 6
        s_next.append(sliding_variable(x, reference_state(waypoints)))
        s_bar = reaching_reference(k + 1, guidance.k_start, guidance.s_0, PAPER.convergence_steps)
        predicted.append(s_bar + d_k - bounds.d_0)
        forces.append(force)
    return np.array(s_next), np.array(predicted), np.array(forces)


TICKS = int(PAPER.convergence_steps.max()) + 200  # 26 s: the reaching phase and 20 s of band
AFTER = int(PAPER.convergence_steps.max())        # s_{k+1} with k + 1 >= tau: s_bar = 0


@pytest.mark.parametrize('model', ['gaussian', 'gust', 'slow', 'corners'])
def test_band_holds_for_any_disturbance_inside_the_bounds(model):
    s_next, predicted, forces = fly_ideal(winds(model), TICKS)
    assert (forces >= F_MIN).all() and (forces <= F_MAX).all()
    # eq. 20 on every tick of every mission: a few ulps of the O(1) m quantities of eq. 6, 23
    np.testing.assert_allclose(s_next, predicted, rtol=0, atol=1e-12)
    delta = SmcGuidance(PAPER).bounds.delta_d
    band = np.abs(s_next[AFTER - 1:])  # index k holds s_{k+1}
    assert (band <= delta + 1e-12).all(), band.max(axis=(0, 1)) / delta
    # and the disturbance uses the band: the check is not vacuous
    assert (band.max(axis=(0, 1)) > 0.3 * delta).all()


@pytest.mark.parametrize('model', ['gust', 'slow', 'corners'])
def test_band_breaks_past_the_bounds(model):
    # wind 2x past the design bounds: the guarantee is gone and the check shows it
    s_next, _, _ = fly_ideal(winds(model, scale=2.0), TICKS)
    delta = SmcGuidance(PAPER).bounds.delta_d
    assert (np.abs(s_next[AFTER - 1:]) > delta).any()


def test_batched_guidance_rows_equal_the_single_guidance():
    s_next, _, _ = fly_ideal(winds('gust')[:3], 80)
    for i in range(3):
        wind = winds('gust')[i]
        single = SmcGuidance(PAPER)
        x = np.zeros(6)
        for k in range(80):
            command = single.update(k, x[:3], x[3:], WAYPOINT)
            f_k = matvec_last(single.model.B, wind.sample()) / PAPER.mass
            x = single.model.step(x, command.control_input, f_k)
            np.testing.assert_array_equal(sliding_variable(x, reference_state(WAYPOINT)),
                                          s_next[k, i])
