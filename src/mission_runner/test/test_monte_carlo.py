"""The ``monte_carlo`` executable: outputs, statistics against single runs, bad input."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
import subprocess
import sys

from ament_index_python.packages import get_package_prefix
from mission_runner.closed_loop import ClosedLoop
from mission_runner.mission_config import MissionConfig
from mission_runner.mission_stats import SMALLER_IS_WORSE
import numpy as np
import pytest

PAPER_MISSION = Path(__file__).resolve().parents[3] / 'config' / 'paper_mission.yaml'
SEEDS = list(range(6))


def executable() -> Path:
    prefix = Path(get_package_prefix('mission_runner'))
    return prefix / 'lib' / 'mission_runner' / 'monte_carlo'


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(executable()), *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)


@pytest.fixture(scope='module')
def short_mission(tmp_path_factory) -> Path:
    """Return the paper config with a short mission: climb to 1 m, 0.5 m sideways (about 5 s)."""
    text = PAPER_MISSION.read_text()
    paper_waypoints = ('waypoints: [0.0, 0.0, 3.0,  3.0, 0.0, 3.0,  3.0, 3.0, 3.0,  '
                       '6.0, 3.0, 3.0,  6.0, 3.0, 0.0]')
    assert paper_waypoints in text and 'convergence_steps: [60, 60, 60]' in text
    text = text.replace(paper_waypoints, 'waypoints: [0.0, 0.0, 1.0,  0.5, 0.0, 1.0]')
    text = text.replace('convergence_steps: [60, 60, 60]', 'convergence_steps: [15, 15, 15]')
    path = tmp_path_factory.mktemp('config') / 'short_mission.yaml'
    path.write_text(text)
    return path


@pytest.fixture(scope='module')
def study(short_mission, tmp_path_factory):
    """Single runs of the seeds, then the CLI on them with a max duration that some miss."""
    mission = MissionConfig.from_file(short_mission)
    complete = {}
    for seed in SEEDS:
        loop = ClosedLoop(dataclasses.replace(
            mission, plant=dataclasses.replace(mission.plant, seed=seed)))
        assert loop.run(20.0)
        complete[seed] = loop.sequencer.complete_tick
    ticks = sorted(complete.values())
    cut = ticks[len(ticks) // 2]   # a completion at tick <= cut makes it in time
    assert ticks[0] <= cut < ticks[-1], ticks  # both outcomes among the seeds
    max_duration = (cut + 0.5) * mission.guidance.sampling_time
    out = tmp_path_factory.mktemp('mc') / 'out'
    result = run('--runs', str(len(SEEDS)), '--seed', str(SEEDS[0]), '--workers', '2',
                 '--config', str(short_mission), '--out', str(out),
                 '--max-duration', f'{max_duration:.3f}', cwd=out.parent)
    assert result.returncode == 0, result.stdout + result.stderr
    return complete, cut, out, result, mission.guidance.sampling_time


def test_without_max_duration_the_configs_applies(study, short_mission, tmp_path):
    """No ``--max-duration``: the config's quad_sim_node.max_duration, as the graph stops."""
    complete, cut, _, _, period = study
    limit = (cut + 0.5) * period   # the cut of the study fixture, now set in the file
    text = short_mission.read_text()
    assert 'max_duration: 120.0 ' in text
    config = tmp_path / 'limited.yaml'
    config.write_text(text.replace('max_duration: 120.0 ', f'max_duration: {limit:.3f} '))
    out = tmp_path / 'out'
    result = run('--runs', str(len(SEEDS)), '--seed', str(SEEDS[0]), '--workers', '1',
                 '--config', str(config), '--out', str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    doc = json.loads((out / 'monte_carlo.json').read_text())
    assert doc['max_duration_s'] == pytest.approx(limit, abs=1e-12)
    assert doc['per_mission']['completed'] == [complete[s] <= cut for s in SEEDS]


def test_writes_json_markdown_and_readable_pngs(study):
    _, _, out, result, _ = study
    doc = json.loads((out / 'monte_carlo.json').read_text())
    table = (out / 'monte_carlo.md').read_text()
    assert '**Success rate:' in table
    for name, d in doc['metrics'].items():
        assert f"| `{name}` | {d['unit']} | {d['n']} |" in table
    pngs = sorted(out.glob('hist_*.png'))
    assert {p.name for p in pngs} >= {'hist_mission_time_s.png', 'hist_band_fraction.png',
                                      'hist_cross_track_max_m.png'}
    for png in pngs:
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and png.stat().st_size > 5000
    assert 'success' in result.stdout and str(out / 'monte_carlo.json') in result.stdout


def test_success_rate_and_times_match_single_runs(study):
    complete, cut, out, _, period = study
    doc = json.loads((out / 'monte_carlo.json').read_text())
    in_time = [complete[s] <= cut for s in SEEDS]
    assert doc['per_mission']['seed'] == SEEDS
    assert doc['per_mission']['completed'] == in_time
    assert doc['success_rate'] == pytest.approx(np.mean(in_time), abs=0, rel=1e-15)
    assert doc['completed'] == sum(in_time)
    expected = [complete[s] * period if ok else None for s, ok in zip(SEEDS, in_time)]
    np.testing.assert_allclose([t if t is not None else np.nan
                                for t in doc['per_mission']['mission_time_s']],
                               [t if t is not None else np.nan for t in expected], rtol=1e-12)


def test_percentiles_match_a_direct_computation(study):
    _, _, out, _, _ = study
    doc = json.loads((out / 'monte_carlo.json').read_text())
    assert len(doc['metrics']) > 20
    for name, d in doc['metrics'].items():
        values = np.array([v for v in doc['per_mission'][name] if v is not None], dtype=float)
        assert d['n'] == len(values), name
        if not len(values):
            continue
        low = name.startswith(SMALLER_IS_WORSE)
        assert d['median'] == pytest.approx(np.median(values), rel=1e-12, abs=1e-15), name
        assert d['p95'] == pytest.approx(np.percentile(values, 5 if low else 95), rel=1e-12,
                                         abs=1e-15), name
        assert d['worst'] == (values.min() if low else values.max()), name
    # by hand for the mission time: 95th percentile of the completed ones, linear interpolation
    times = np.sort([t for t in doc['per_mission']['mission_time_s'] if t is not None])
    position = 0.95 * (len(times) - 1)
    lower = int(np.floor(position))
    by_hand = times[lower] + (position - lower) * (times[min(lower + 1, len(times) - 1)]
                                                   - times[lower])
    assert doc['metrics']['mission_time_s']['p95'] == pytest.approx(by_hand, rel=1e-12)


def test_wind_scale_multiplies_the_plant_bounds_only(short_mission, tmp_path):
    out = tmp_path / 'scaled'
    result = run('--runs', '1', '--seed', '3', '--workers', '1', '--config', str(short_mission),
                 '--out', str(out), '--max-duration', '0.5', '--wind-scale', '2.5',
                 '--wind-model', 'gust', cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    doc = json.loads((out / 'monte_carlo.json').read_text())
    assert doc['wind_model'] == 'gust' and doc['wind_scale'] == 2.5
    np.testing.assert_allclose(doc['plant_wind_force_max_n'], [0.5, 0.5, 0.375])
    np.testing.assert_allclose(doc['plant_wind_force_min_n'], [-0.5, -0.5, -0.375])
    np.testing.assert_allclose(doc['design_disturbance_force_max_n'], [0.2, 0.2, 0.15])
    assert doc['success_rate'] == 0.0  # 0.5 s is too short for any mission


def test_the_numpy_kernel_flies_the_same_missions(study, short_mission, tmp_path):
    """``--kernel numpy`` (the reference path) gives the default compiled kernel's results."""
    complete, cut, out, _, period = study
    reference = tmp_path / 'numpy'
    result = run('--runs', str(len(SEEDS)), '--seed', str(SEEDS[0]), '--workers', '1',
                 '--config', str(short_mission), '--out', str(reference), '--kernel', 'numpy',
                 '--max-duration', f'{(cut + 0.5) * period:.3f}', cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    compiled = json.loads((out / 'monte_carlo.json').read_text())['per_mission']
    numpy_path = json.loads((reference / 'monte_carlo.json').read_text())['per_mission']
    assert numpy_path.keys() == compiled.keys()
    for name, values in compiled.items():
        expected = [np.nan if v is None else v for v in numpy_path[name]]
        # 1e-12: the metrics' square roots, hypot and atan2 (C library against numpy)
        np.testing.assert_allclose([np.nan if v is None else v for v in values], expected,
                                   rtol=1e-12, atol=1e-12, err_msg=name)


@pytest.mark.parametrize('args, names', [
    (['--runs', '0'], '--runs'),
    (['--runs', 'x'], '--runs'),
    (['--runs', '3', '--seed', '-2'], '--seed'),
    (['--runs', '3', '--workers', '0'], '--workers'),
    (['--runs', '3', '--wind-scale', '-1'], '--wind-scale'),
    (['--runs', '3', '--wind-scale', 'nan'], '--wind-scale'),
    (['--runs', '3', '--wind-model', 'storm'], '--wind-model'),
    (['--runs', '3', '--kernel', 'fortran'], '--kernel'),
    (['--runs', '3', '--max-duration', '0'], '--max-duration'),
    (['--runs', '3', '--config', '/nonexistent/mission.yaml'], '/nonexistent/mission.yaml'),
    (['--runs', '3', '--out', '/proc/monte_carlo_out'], '--out'),
    (['--seed', '1'], '--runs'),
])
def test_bad_input_gives_one_line_and_exit_2(args, names, tmp_path):
    result = run(*args, cwd=tmp_path)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('monte_carlo: error:'), result.stderr
    assert names in lines[0]
    assert not list(tmp_path.iterdir())  # nothing written


def test_bad_config_value_is_named(short_mission, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(short_mission.read_text().replace('wind_model: gaussian', 'wind_model: storm'))
    result = run('--runs', '2', '--config', str(bad), '--out', str(tmp_path / 'o'), cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip() == ('monte_carlo: error: quad_sim_node.wind_model: expected one '
                                     "of 'gaussian', 'gust', 'slow', got 'storm'")


SIMULATE_TWICE = """
import sys
from mission_runner.monte_carlo import simulate, Study
import numpy as np
seeds = [3, 4, 5, 6, 7]
one = simulate(Study(sys.argv[1]), seeds, 1)
three = simulate(Study(sys.argv[1]), seeds, 3)
assert one.keys() == three.keys() and one['seed'].tolist() == seeds
for name in one:   # rows are independent of the batch they fly in: tolerance 0
    np.testing.assert_array_equal(three[name], one[name], err_msg=name)
print('equal')
"""


def test_simulate_in_three_processes_equals_one():
    """
    ``simulate`` flies its first chunk in its process and the others in spawned ones.

    In a process of its own, whose multiprocessing resource tracker ends with it.
    """
    done = subprocess.run([sys.executable, '-c', SIMULATE_TWICE, str(PAPER_MISSION)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ['equal']
