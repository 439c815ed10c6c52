"""
The vectorised closed loop against single ClosedLoop runs of the same seeds.

Rows of a batch must equal the single runs bit for bit (the cores share every equation and
compute it element-wise in the same order), so positions are compared with tolerance 0 at
every attitude step, and detection and completion ticks exactly. The batch's metrics are
checked against a direct, loop-by-loop computation of their definitions from the single
flight's history (``batch_loop`` docstring), and against ``mission_analysis.metrics`` (the
metrics of one flight's record), which must agree with them.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

from mission_runner.batch_loop import BatchClosedLoop, segment_distance
from mission_runner.closed_loop import ClosedLoop
from mission_runner.mission_config import MissionConfig
from mission_runner.offline_runner import summarize
import numpy as np
import pytest
from quad_sim.measurement_params import MeasurementConfig
from smc_guidance.guidance_law import SmcGuidanceBatch

PAPER_MISSION = Path(__file__).resolve().parents[3] / 'config' / 'paper_mission.yaml'
PAPER_SEEDS = [0, 3, 8, 13]
MAX_DURATION = 120.0  # s, the offline runner's default


def mission_with(seed: int | None = None, **plant) -> MissionConfig:
    """Return the paper mission; ``plant`` overrides PlantConfig fields (e.g. wind_model)."""
    mission = MissionConfig.from_file(PAPER_MISSION, seed)
    return dataclasses.replace(mission, plant=dataclasses.replace(mission.plant, **plant))


def fly_batch(mission: MissionConfig, seeds: list[int], max_duration: float,
              guidance=None) -> tuple[BatchClosedLoop, np.ndarray]:
    """Return the batch, and the measured state of every step, (steps, N, 17)."""
    loop = BatchClosedLoop(mission, seeds, guidance)
    end_ns = int(round(max_duration * 1e9))
    states = []
    while loop.time_ns <= end_ns and not loop.finished.all():
        loop.step()
        states.append(loop.measured_state.copy())
    loop.finished[:] = True
    return loop, np.array(states)


def fly_single(mission: MissionConfig, seed: int, max_duration: float) -> ClosedLoop:
    loop = ClosedLoop(dataclasses.replace(
        mission, plant=dataclasses.replace(mission.plant, seed=seed)))
    loop.run(max_duration)
    return loop


def assert_rows_equal_single_runs(mission, seeds, batch, states, max_duration, singles=None):
    results = batch.results()
    for i, seed in enumerate(seeds):
        single = singles[seed] if singles else fly_single(mission, seed, max_duration)
        h = single.history.arrays()
        n = len(h['step_position'])
        assert results['seed'][i] == seed
        assert int(results['end_ns'][i]) == int(h['step_time_ns'][-1]), seed  # same last step
        assert results['steps'][i] == n
        # tolerance 0: identical floating-point operations in the same order
        np.testing.assert_array_equal(states[:n, i, 0:3], h['step_position'], str(seed))
        np.testing.assert_array_equal(states[:n, i, 3:6], h['step_velocity'], str(seed))
        np.testing.assert_array_equal(states[:n, i, 6:10], h['step_quaternion'], str(seed))
        np.testing.assert_array_equal(states[:n, i, 13:17], h['step_rotor_speeds'], str(seed))
        detected = [int(t) for t in results['detection_tick'][i] if t >= 0]
        assert detected == single.sequencer.detection_ticks, seed
        complete = int(results['complete_tick'][i])
        assert (None if complete < 0 else complete) == single.sequencer.complete_tick, seed


@pytest.fixture(scope='module')
def paper_batch():
    mission = mission_with()
    batch, states = fly_batch(mission, PAPER_SEEDS, MAX_DURATION)
    singles = {seed: fly_single(mission, seed, MAX_DURATION) for seed in PAPER_SEEDS}
    return mission, batch, states, singles


def test_paper_missions_batch_rows_equal_single_runs_bit_for_bit(paper_batch):
    mission, batch, states, singles = paper_batch
    results = batch.results()
    assert results['completed'].all()  # four whole paper missions, to completion
    assert len(set(results['complete_tick'].tolist())) > 1  # they end apart...
    assert batch.missions.size < len(PAPER_SEEDS)  # ...and the finished ones were dropped
    assert_rows_equal_single_runs(mission, PAPER_SEEDS, batch, states, MAX_DURATION)


@pytest.mark.parametrize('model', ['gust', 'slow'])
def test_short_batches_under_the_stress_winds_equal_single_runs(model):
    mission = mission_with(wind_model=model)
    batch, states = fly_batch(mission, [2, 21], 4.0)
    assert_rows_equal_single_runs(mission, [2, 21], batch, states, 4.0)
    assert not np.array_equal(states[:, 0, :3], states[:, 1, :3])  # two different winds


@pytest.mark.parametrize('switches', [
    {'motor_time_constant': 0.0}, {'ideal_attitude': True}, {'ground_contact': False},
    {'motor_time_constant': 0.0, 'ideal_attitude': True, 'ground_contact': False}])
def test_short_batches_with_the_plant_switches_equal_single_runs(switches):
    mission = mission_with(**switches)
    batch, states = fly_batch(mission, [5, 6], 8.0)   # take-off and the start of w2
    assert_rows_equal_single_runs(mission, [5, 6], batch, states, 8.0)


NOISY_SEEDS = [3, 8]


@pytest.fixture(scope='module')
def noisy_batch():
    """Every measurement source on, 1 observation period late (20 ms at 50 Hz)."""
    noisy = MeasurementConfig(
        position_noise_std=(0.01, 0.01, 0.005), velocity_noise_std=(0.02, 0.02, 0.01),
        position_bias_std=(0.01, 0.01, 0.02), position_bias_time_constant=20.0,
        velocity_bias_std=(0.0, 0.0, 0.005), delay=1,
        attitude_noise_std=(0.002, 0.002, 0.004), body_rate_noise_std=(0.01, 0.01, 0.01))
    mission = dataclasses.replace(mission_with(), measurement=noisy,
                                  observation_period_ns=20_000_000)
    batch, states = fly_batch(mission, NOISY_SEEDS, MAX_DURATION)
    singles = {seed: fly_single(mission, seed, MAX_DURATION) for seed in NOISY_SEEDS}
    return mission, batch, states, singles


def test_noisy_delayed_batch_rows_equal_single_runs_bit_for_bit(noisy_batch):
    """
    Whole missions with noise, bias and delay (the fixture).

    Each row draws its noise from its own seed's generators as the single run does.
    """
    mission, batch, states, singles = noisy_batch
    assert batch.results()['completed'].all()
    assert_rows_equal_single_runs(mission, NOISY_SEEDS, batch, states, MAX_DURATION, singles)


def test_a_different_seed_changes_the_flight(paper_batch):
    # the comparison above can fail: rows of other seeds differ from each other
    _, _, states, _ = paper_batch
    assert np.abs(states[100:3000, 0, :3] - states[100:3000, 1, :3]).max() > 1e-3


class _ForceOnly:
    """A batched law whose commands carry no thrust and attitude: the loop derives them."""

    def __init__(self, inner: SmcGuidanceBatch) -> None:
        self.inner = inner

    def update(self, k, positions, velocities, waypoints):
        c = self.inner.update(k, positions, velocities, waypoints)
        return type('Command', (), {'force': c.force, 'control_input': c.control_input})()


def test_the_guidance_hook_takes_a_law_that_returns_only_a_force():
    mission = mission_with()
    seeds = [4, 5]
    reference, expected = fly_batch(mission, seeds, 3.0)
    hooked, states = fly_batch(mission, seeds, 3.0,
                               _ForceOnly(SmcGuidanceBatch(mission.guidance, len(seeds))))
    np.testing.assert_array_equal(states, expected)
    np.testing.assert_array_equal(hooked.results()['thrust_max_n'],
                                  reference.results()['thrust_max_n'])


# --- metrics -----------------------------------------------------------------------------

def distance_to_segment(r: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """
    Oracle, independent of ``segment_distance``.

    The nearer end when the foot of the perpendicular falls outside a..b, else the perpendicular
    |(r - a) x (b - a)| / |b - a|.
    """
    ab, ar = b - a, r - a
    if ar @ ab <= 0.0:
        return math.dist(r, a)
    if (r - b) @ ab >= 0.0:
        return math.dist(r, b)
    return float(np.linalg.norm(np.cross(ar, ab)) / np.linalg.norm(ab))


@pytest.mark.parametrize('point, expected', [
    ([1.0, 3.0, 0.0], 3.0),     # beside the segment: the perpendicular
    ([-3.0, 4.0, 0.0], 5.0),    # before its start: 3-4-5 to (0, 0, 0)
    ([5.0, 0.0, 4.0], 5.0),     # beyond its end: 3-4-5 to (2, 0, 0)
    ([2.0, 0.0, 0.0], 0.0),     # its end itself
])
def test_segment_distance_by_hand(point, expected):
    start, end = np.array([0.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0])
    point = np.array(point)
    got = segment_distance(point, start, end - start, 4.0)
    assert got == expected          # every step is exact in binary for these numbers
    assert distance_to_segment(point, start, end) == expected
    batch = segment_distance(np.array([point, point]), start, end - start, 4.0)
    np.testing.assert_array_equal(batch, [expected, expected])


def direct_metrics(mission: MissionConfig, single: ClosedLoop) -> dict:
    """Return the batch_loop docstring's definitions, evaluated loop by loop on one flight."""
    h = single.history.arrays()
    w = mission.waypoints.waypoints
    start = np.asarray(mission.plant.initial_position, dtype=float)
    ends = np.vstack([start, w])  # ends[j] -> ends[j + 1] is segment j (0-based)
    period_ns = mission.sampling_period_ns
    ticks_of_step = h['step_time_ns'] // period_ns
    active = h['tick_active_index'][ticks_of_step]
    positions = h['step_position']
    cross, nearest = [], []
    for r, j in zip(positions, active):
        cross.append(distance_to_segment(r, ends[j], ends[j + 1]))
        nearest.append(min(distance_to_segment(r, ends[m], ends[m + 1]) for m in range(len(w))))
    detections = single.sequencer.detection_ticks
    overshoot = []
    for j, k_j in enumerate(detections):
        k_next = detections[j + 1] if j + 1 < len(detections) else None
        direction = (ends[j + 1] - ends[j]) / np.linalg.norm(ends[j + 1] - ends[j])
        window = [r for r, t in zip(positions, h['step_time_ns'])
                  if t >= k_j * period_ns and (k_next is None or t < k_next * period_ns)]
        overshoot.append(max(0.0, max(float((r - w[j]) @ direction) for r in window)))
    tau = mission.guidance.convergence_steps
    delta = single.guidance.bounds.delta_d
    s, s_bar = h['tick_sliding_surface'], h['tick_reaching_reference']
    counted = s_bar == 0.0
    inside = counted & (np.abs(s) <= delta)
    tick_step = np.searchsorted(h['step_time_ns'], h['tick_time_ns'])
    s_true = (h['step_position'][tick_step] - h['tick_active_waypoint']
              + h['step_velocity'][tick_step])   # eq. 12 of the true state
    inside_true = counted & (np.abs(s_true) <= delta)
    q = h['step_quaternion']
    tilt = 2.0 * np.arctan2(np.hypot(q[:, 0], q[:, 1]), np.hypot(q[:, 2], q[:, 3]))
    u = h['tick_control_input']
    assert tau.shape == (3,)
    return {
        'mission_time_s': single.sequencer.complete_tick * mission.guidance.sampling_time,
        'detection_time_s': [k * mission.guidance.sampling_time for k in detections],
        'final_hover_error_m': float(np.linalg.norm(positions[-1] - w[-1])),
        'cross_track_max_m': max(cross),
        'cross_track_rms_m': math.sqrt(np.mean(np.square(cross))),
        'path_deviation_max_m': max(nearest),
        'path_deviation_rms_m': math.sqrt(np.mean(np.square(nearest))),
        'overshoot_m': overshoot,
        'overshoot_max_m': max(overshoot),
        'band_fraction': inside.sum(axis=0) / counted.sum(axis=0),
        'band_ratio_max': np.array([np.abs(s[counted[:, i], i]).max() / delta[i]
                                    for i in range(3)]),
        'band_fraction_true': inside_true.sum(axis=0) / counted.sum(axis=0),
        'band_ratio_max_true': np.array([np.abs(s_true[counted[:, i], i]).max() / delta[i]
                                         for i in range(3)]),
        'max_tilt_deg': float(np.degrees(tilt.max())),
        'thrust_min_n': float(h['tick_thrust'].min()),
        'thrust_max_n': float(h['tick_thrust'].max()),
        'u_total_variation': np.abs(np.diff(u, axis=0)).sum(axis=0),
        'control_effort': float(np.sum(u * u) * mission.guidance.sampling_time),
    }


@pytest.mark.parametrize('flights', ['paper_batch', 'noisy_batch'])
def test_batch_metrics_equal_a_direct_computation_from_the_single_history(flights, request):
    mission, batch, _, singles = request.getfixturevalue(flights)
    results = batch.results()
    for i, seed in enumerate(singles):
        expected = direct_metrics(mission, singles[seed])
        for name, value in expected.items():
            # 1e-12: the same quantities summed in another order (RMS, effort, variation), the
            # distances by another formula (the cross-product oracle)
            np.testing.assert_allclose(results[name][i], value, rtol=1e-12, atol=1e-12,
                                       err_msg=f'{name}, seed {seed}')
    assert results['completed'].all()


def test_the_readme_seed_0_band_figures_of_the_100_hz_inner_loop(tmp_path):
    # the README's Analysis figures for seed 0 on z, flown at the former 100 Hz attitude rate:
    # 44 % of the ticks in the band (15 of 34), |s^3| <= 4.5 delta_d
    text = PAPER_MISSION.read_text()
    assert 'attitude_rate: 500.0' in text
    config = tmp_path / 'paper_mission_100hz.yaml'
    config.write_text(text.replace('attitude_rate: 500.0', 'attitude_rate: 100.0'))
    batch, _ = fly_batch(MissionConfig.from_file(config), [0], MAX_DURATION)
    results = batch.results()
    assert results['band_fraction'][0, 2] == 15 / 34
    assert 4.5 < results['band_ratio_max'][0, 2] < 4.6


def test_without_noise_the_true_band_is_the_guidance_band(paper_batch):
    # the guidance read the true state: its s_k is the true s_k, bit for bit
    _, batch, _, singles = paper_batch
    results = batch.results()
    for name in ('band_fraction', 'band_ratio_max'):
        np.testing.assert_array_equal(results[f'{name}_true'], results[name])
    h = singles[PAPER_SEEDS[0]].history.arrays()
    tick_step = np.searchsorted(h['step_time_ns'], h['tick_time_ns'])
    np.testing.assert_array_equal(h['tick_measured_position'], h['step_position'][tick_step])


def test_with_noise_the_two_bands_differ(noisy_batch):
    # the test above can fail: what the guidance read moves its band away from the truth's
    results = noisy_batch[1].results()
    assert not np.array_equal(results['band_ratio_max_true'], results['band_ratio_max'])


@pytest.mark.parametrize('flights', ['paper_batch', 'noisy_batch'])
def test_batch_metrics_agree_with_the_flight_record_metrics(flights, request, tmp_path):
    """Check the same definitions as ``mission_analysis.metrics`` on the offline history."""
    from mission_analysis.flight_record import FlightRecord
    from mission_analysis.metrics import compute_metrics

    mission, batch, _, singles = request.getfixturevalue(flights)
    results = batch.results()
    for i, seed in enumerate(list(singles)[:2]):
        single = singles[seed]
        folder = tmp_path / f'seed{seed}'
        folder.mkdir()
        np.savez(folder / 'history.npz', **single.history.arrays())
        (folder / 'summary.json').write_text(json.dumps(summarize(single, True, PAPER_MISSION)))
        m = compute_metrics(FlightRecord.from_history(folder / 'history.npz', PAPER_MISSION))
        # the settle rule on what the waypoint manager read completes where its status did
        assert m['settle_rule_time_s'] == m['mission_time_s'] and m['problems'] == [], seed
        pairs = {
            'mission_time_s': m['mission_time_s'],
            'final_hover_error_m': m['final_hover_error_m'],
            'cross_track_max_m': m['cross_track']['max_m'],
            'cross_track_rms_m': m['cross_track']['rms_m'],
            'path_deviation_max_m': m['path_deviation']['max_m'],
            'path_deviation_rms_m': m['path_deviation']['rms_m'],
            'overshoot_m': [o['overshoot_m'] for o in m['overshoot']],
            'band_fraction': [m['sliding_band'][a]['fraction_inside'] for a in 'xyz'],
            'band_ratio_max': [m['sliding_band'][a]['max_ratio'] for a in 'xyz'],
            'band_fraction_true': [m['sliding_band_true'][a]['fraction_inside'] for a in 'xyz'],
            'band_ratio_max_true': [m['sliding_band_true'][a]['max_ratio'] for a in 'xyz'],
            'detection_time_s': [w['detected_time_s'] for w in m['waypoints']],
            'max_tilt_deg': m['tilt_deg']['vehicle_max'],
            'thrust_min_n': m['thrust_n']['min'],
            'thrust_max_n': m['thrust_n']['max'],
            'u_total_variation': [m['chattering']['u'][a]['total_m_s2'] for a in 'xyz'],
        }
        for name, value in pairs.items():
            np.testing.assert_allclose(results[name][i], value, rtol=1e-9, atol=1e-12,
                                       err_msg=f'{name}, seed {seed}')


def test_missions_out_of_time_are_frozen_at_the_max_duration():
    mission = mission_with()
    batch, states = fly_batch(mission, [1, 2], 5.0)
    results = batch.results()
    assert not results['completed'].any()
    assert np.isnan(results['mission_time_s']).all()
    steps = 5 * 10**9 // mission.plant.attitude_step_ns + 1  # t = 0 .. 5 s, as ClosedLoop
    assert results['steps'].tolist() == [steps, steps]
    assert results['sim_time_s'].tolist() == [5.0, 5.0]
    np.testing.assert_array_equal(np.isnan(results['detection_time_s'][:, 1:]), True)
    np.testing.assert_allclose(results['final_hover_error_m'],
                               np.linalg.norm(states[-1, :, :3] - [6.0, 3.0, 0.0], axis=1))


def test_the_pid_baseline_flies_in_the_batch_as_it_flies_alone():
    """
    Check the hook for another law.

    Smc_guidance.cascaded_pid's batch in place of the SMC.
    """
    pid = pytest.importorskip('smc_guidance.cascaded_pid')
    from quad_common.params import load_params_file, node_values

    values = node_values(load_params_file(PAPER_MISSION), 'smc_guidance_node')
    config = pid.PidConfig.from_params(values)
    mission = mission_with()
    seeds = [6, 7]
    batch, states = fly_batch(mission, seeds, 3.0, pid.BatchedCascadedPid(config, len(seeds)))
    for i, seed in enumerate(seeds):
        single = ClosedLoop(mission_with(seed))
        single.guidance = pid.CascadedPid(config)
        single.run(3.0)
        np.testing.assert_array_equal(states[:, i, :3], single.history.arrays()['step_position'])
    smc, smc_states = fly_batch(mission, seeds, 3.0)
    assert np.abs(states[-1, :, :3] - smc_states[-1, :, :3]).max() > 1e-3  # another law
