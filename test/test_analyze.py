"""
System test of ``analyze``.

A node-graph bag and the offline runner's history of the same seed give the same record and the
same metrics; every output is written; bad input is one line.

One module-scoped set of flights serves every test: scripts/run_mission.sh with seed 5, the
offline runner with seed 5, both analysed by the installed ``analyze`` executable.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess

from mission_analysis.figures import FIGURES
from mission_analysis.flight_record import from_bag, from_history
from mission_analysis.metrics import compute_metrics
import numpy as np
import pytest
from support.environment import caller_environment

SEED = '5'
LENGTH_TOLERANCE = 1e-9   # m: metrics in m (keys ending in _m) agree to this
RELATIVE_TOLERANCE = 1e-6  # every other float metric (ratios, angles, per-second values)
# The recorder may match the latched (depth 1) /waypoints/active after the first ticks were
# published and lose them; analyze then infers them (eq. 19) and says so in this line.
LATE_LATCHED = 'analyze: warning: /waypoints/active: '
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def run(args, timeout: float = 300) -> subprocess.CompletedProcess:
    env = caller_environment()
    env.pop('ROS_DOMAIN_ID', None)  # run_mission.sh picks a free one of its own
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, env=env,
                          timeout=timeout)


@pytest.fixture(scope='module')
def flights(repo_root, ros_executable, tmp_path_factory):
    base = tmp_path_factory.mktemp('analyze')
    config = repo_root / 'config/paper_mission.yaml'
    graph = run([repo_root / 'scripts/run_mission.sh', '--seed', SEED, '--out', base / 'graph'],
                timeout=600)
    assert graph.returncode == 0, graph.stdout + graph.stderr
    offline = run([ros_executable('mission_runner', 'offline_runner'), '--config', config,
                   '--seed', SEED, '--out', base / 'offline'])
    assert offline.returncode == 0, offline.stderr
    analyze = ros_executable('mission_analysis', 'analyze')
    graph_analysis = run([analyze, base / 'graph/bag'])
    offline_analysis = run([analyze, '--history', base / 'offline/history.npz',
                            '--config', config])
    return {'base': base, 'config': config, 'analyze': analyze,
            'graph': base / 'graph', 'offline': base / 'offline',
            'graph_analysis': graph_analysis, 'offline_analysis': offline_analysis}


def test_analyze_writes_every_figure_metrics_and_report(flights):
    for name in ('graph', 'offline'):
        result = flights[f'{name}_analysis']
        assert result.returncode == 0, result.stdout + result.stderr
        assert all(line.startswith(LATE_LATCHED) for line in result.stderr.splitlines()), \
            result.stderr
        folder = flights[name]
        assert f"wrote {folder / 'metrics.json'}, {folder / 'report.md'}" in result.stdout
        report = (folder / 'report.md').read_text()
        for figure in FIGURES:
            data = (folder / figure).read_bytes()
            assert data[:8] == PNG_MAGIC and len(data) > 20_000, figure
            assert f']({figure})' in report, figure
        json.loads((folder / 'metrics.json').read_text())


def assert_same(a, b, path: str = '', key: str = '') -> None:
    """
    Equal structure and values: lengths (keys ending in _m) within LENGTH_TOLERANCE.

    Other floats within RELATIVE_TOLERANCE (and LENGTH_TOLERANCE absolute), the rest equal.
    """
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for name in a:
            assert_same(a[name], b[name], f'{path}/{name}', name)
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f'{path}[{i}]', key)
    elif isinstance(a, float) and isinstance(b, float):
        relative = 0.0 if key.endswith('_m') else RELATIVE_TOLERANCE
        assert math.isclose(a, b, rel_tol=relative, abs_tol=LENGTH_TOLERANCE), \
            f'{path}: {a} != {b}'
    else:
        assert a == b, f'{path}: {a!r} != {b!r}'


def test_graph_bag_and_offline_history_give_the_same_metrics(flights):
    graph = json.loads((flights['graph'] / 'metrics.json').read_text())
    offline = json.loads((flights['offline'] / 'metrics.json').read_text())
    assert graph.pop('source') != offline.pop('source')
    assert offline.pop('problems') == []
    assert all(p.startswith(LATE_LATCHED.split('warning: ')[1]) for p in graph.pop('problems'))
    assert_same(graph, offline)
    assert graph['completed'] and graph['completion_source'] == 'mission status'


def test_graph_bag_and_offline_history_give_the_same_record(flights):
    """
    Times, ticks and waypoints equal; every float array within 1e-9.

    (the graph and the runner agree to 1e-9 m): s_bar recomputed from the bag (eq. 21) is the
    guidance's own, and the applied u rebuilt from the setpoints is the applied u.
    """
    bag = from_bag(flights['graph'] / 'bag', flights['graph'] / 'config.yaml')
    history = from_history(flights['offline'] / 'history.npz', flights['config'])
    for name in ('state_t_ns', 'tick_t_ns', 'tick_k', 'active_index', 'active_waypoint',
                 'wind_t_ns'):
        np.testing.assert_array_equal(getattr(bag, name), getattr(history, name), name)
    for name in ('position', 'velocity', 'quaternion', 'sliding_surface', 'reaching_reference',
                 'control_input', 'applied_control_input', 'thrust', 'attitude_setpoint',
                 'wind_force', 'measured_position', 'measured_velocity', 'true_position',
                 'true_velocity'):
        np.testing.assert_allclose(getattr(bag, name), getattr(history, name), rtol=0,
                                   atol=LENGTH_TOLERANCE, err_msg=name)
    assert bag.status_complete_ns == history.status_complete_ns is not None


def test_metrics_agree_with_the_offline_runners_summary(flights):
    summary = json.loads((flights['offline'] / 'summary.json').read_text())
    metrics = json.loads((flights['offline'] / 'metrics.json').read_text())
    assert metrics['mission_time_s'] == summary['mission_time_s']
    assert metrics['settle_rule_time_s'] == summary['mission_time_s']
    assert [w['detected_tick'] for w in metrics['waypoints']] == \
        [w['detected_tick'] for w in summary['waypoints']]
    assert [c['verdict'] for c in metrics['condition_22']] == \
        [p['condition_22'] for p in summary['reaching_phases']]
    assert [c['k_start'] for c in metrics['condition_22']] == \
        [p['k_start'] for p in summary['reaching_phases']]
    assert metrics['final_hover_error_m'] == summary['final_distance_to_last_waypoint_m']


def test_limit_metrics_agree_with_the_guidance_flags(flights, ros_executable, tmp_path):
    """
    With the optional limits on, the ticks at each limit.

    (u of eq. 23 vs the applied u) are the ticks the guidance flagged.
    """
    config = tmp_path / 'limits.yaml'
    text = flights['config'].read_text()
    for old, new in (('control_input_limit: [0.0, 0.0, 0.0]',
                      'control_input_limit: [0.3, 0.3, 0.6]'),
                     ('max_tilt: 0.0 ', 'max_tilt: 0.03 '),
                     ('thrust_min: 0.0 ', 'thrust_min: 9.6 '),
                     ('thrust_max: 0.0 ', 'thrust_max: 10.3 ')):
        assert old in text
        text = text.replace(old, new)
    config.write_text(text)
    result = run([ros_executable('mission_runner', 'offline_runner'), '--config', config,
                  '--seed', SEED, '--out', tmp_path / 'run'])
    assert result.returncode in (0, 1), result.stderr
    history = np.load(tmp_path / 'run/history.npz')
    limits = compute_metrics(from_history(tmp_path / 'run/history.npz', config))['limits']
    flags = history['tick_limited']
    assert limits['u_bound']['ticks'] == flags[:, 0].sum() > 0
    assert limits['tilt']['ticks'] == flags[:, 1].sum() > 0
    assert limits['thrust']['ticks'] == flags[:, 2].sum() > 0
    assert limits['any']['ticks'] == flags.any(axis=1).sum()


def test_bag_without_config_is_one_line_error(flights, tmp_path):
    shutil.copytree(flights['graph'] / 'bag', tmp_path / 'bag')
    result = run([flights['analyze'], tmp_path / 'bag'])
    assert result.returncode == 2
    assert result.stdout == ''
    assert result.stderr.splitlines() == [
        f"analyze: error: no config: {tmp_path / 'config.yaml'} does not exist "
        f"(give the mission parameter file with --config FILE)"]


def test_truncated_bag_is_analysed_as_far_as_it_is_readable(flights, tmp_path):
    """Check a recorder killed mid-flight: the first half of the file, no summary."""
    shutil.copytree(flights['graph'] / 'bag', tmp_path / 'bag')
    shutil.copy(flights['graph'] / 'config.yaml', tmp_path / 'config.yaml')
    mcap = next((tmp_path / 'bag').glob('*.mcap'))
    with mcap.open('r+b') as stream:
        stream.truncate(mcap.stat().st_size // 2)
    result = run([flights['analyze'], tmp_path / 'bag'])
    assert result.returncode == 0, result.stderr
    assert 'Traceback' not in result.stderr
    warnings = [line for line in result.stderr.splitlines() if line.startswith('analyze: ')]
    assert warnings and all(line.startswith('analyze: warning: ') for line in warnings)
    assert any('lost' in line for line in warnings), result.stderr
    metrics = json.loads((tmp_path / 'metrics.json').read_text())
    assert not metrics['completed'] and 0 < metrics['duration_s'] < 30
    for figure in FIGURES:
        assert (tmp_path / figure).is_file(), figure
