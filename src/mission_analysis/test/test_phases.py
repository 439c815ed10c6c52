"""The reaching reference s_bar of eq. 21 rebuilt from the ticks, against a hand computation."""

from __future__ import annotations

from mission_analysis.phases import phase_of_ticks, phase_starts, reaching_reference
import numpy as np


def test_phase_starts_at_the_first_tick_and_at_each_waypoint_change():
    active = np.array([0, 0, 0, 1, 1, 2, 2, 2])
    np.testing.assert_array_equal(phase_starts(active), [0, 3, 5])
    np.testing.assert_array_equal(phase_of_ticks(active), [0, 0, 0, 1, 1, 2, 2, 2])


def test_s_bar_recomputation_equals_eq_21_by_hand():
    """
    Check s_bar over two reaching phases against its closed form.

    tau = [4, 2, 3]; phase 1 from k = 0 with s_0 = [2, -1, 3], phase 2 from k = 5 with
    s_0 = [1, 1.1]: s_bar^i_k = (tau^i + k_{j-1} - k) / tau^i s_0^i while positive, else 0.
    """
    k = np.arange(8)
    active = np.array([0, 0, 0, 0, 0, 1, 1, 1])
    s = np.full((8, 3), 99.0)           # only the phases' first ticks may matter
    s[0] = [2.0, -1.0, 3.0]
    s[5] = [1.0, 1.0, 1.0]
    expected = np.array([
        [2.0, -1.0, 3.0],
        [1.5, -0.5, 2.0],
        [1.0, 0.0, 1.0],
        [0.5, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [1.0, 1.0, 1.0],
        [0.75, 0.5, 2.0 / 3.0],
        [0.5, 0.0, 1.0 / 3.0],
    ])
    got = reaching_reference(k, active, s, np.array([4, 2, 3]))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)
    assert np.all(got[expected == 0.0] == 0.0)      # exactly 0: the band's ticks are exact


def test_s_bar_matches_the_guidance_core():
    from smc_guidance.sliding_mode import reaching_reference as guidance_reference
    rng = np.random.default_rng(3)
    k = np.arange(200)
    active = np.repeat([0, 1, 2, 3], 50)
    s = rng.normal(0.0, 2.0, (200, 3))
    tau = np.array([60, 45, 70])
    got = reaching_reference(k, active, s, tau)
    for start in (0, 50, 100, 150):
        for kk in range(start, start + 50):
            np.testing.assert_array_equal(got[kk], guidance_reference(kk, start, s[start], tau))
