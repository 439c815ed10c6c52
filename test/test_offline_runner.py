"""System tests of the offline runner: the installed executable, run as a user runs it."""

from __future__ import annotations

import json
from pathlib import Path
import subprocess

import numpy as np
import pytest
from quad_common.shared_params import ATTITUDE_RATE

PAPER_WAYPOINTS = np.array([[0, 0, 3], [3, 0, 3], [3, 3, 3], [6, 3, 3], [6, 3, 0]], float)
DETECTION_RADIUS = 0.5  # m, Table 2


def run_offline(ros_executable, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(ros_executable('mission_runner', 'offline_runner')), *args],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


@pytest.fixture(scope='module')
def paper_flight(ros_executable, repo_root, tmp_path_factory):
    out = tmp_path_factory.mktemp('paper')
    result = run_offline(ros_executable, '--config', str(repo_root / 'config/paper_mission.yaml'),
                         '--seed', '7', '--out', str(out), cwd=out)
    return result, out


def test_paper_mission_completes_through_all_waypoints(paper_flight):
    result, out = paper_flight
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'mission COMPLETED' in result.stdout
    summary = json.loads((out / 'summary.json').read_text())
    ticks = [w['detected_tick'] for w in summary['waypoints']]
    assert all(t is not None for t in ticks) and ticks == sorted(ticks)
    assert len(set(ticks)) == len(ticks)
    final = np.array(summary['final_position_m'])
    assert np.linalg.norm(final - PAPER_WAYPOINTS[-1]) <= DETECTION_RADIUS
    for w in summary['waypoints']:
        assert f"w{w['index']} " in result.stdout  # switch times are printed


def test_history_matches_the_summary(paper_flight):
    _, out = paper_flight
    history = np.load(out / 'history.npz')
    summary = json.loads((out / 'summary.json').read_text())
    steps = history['step_time_ns']
    # the attitude loop at the paper config's attitude_rate, no gaps
    np.testing.assert_array_equal(np.diff(steps), round(1e9 / ATTITUDE_RATE.default))
    ticks = history['tick_time_ns']
    np.testing.assert_array_equal(np.diff(ticks), 100_000_000)  # T = 0.1 s
    active = history['tick_active_index']
    # the active index changes exactly at the recorded detection ticks (not at the final one)
    switches = np.flatnonzero(np.diff(active)) + 1
    detected = [w['detected_tick'] for w in summary['waypoints']][:-1]
    np.testing.assert_array_equal(history['tick_k'][switches], detected)
    np.testing.assert_array_equal(history['tick_active_waypoint'][-1], PAPER_WAYPOINTS[-1])
    assert np.all(history['step_position'][:, 2] >= 0.0)  # never below the ground


def test_same_seed_gives_identical_history(paper_flight, ros_executable, repo_root, tmp_path):
    _, first = paper_flight
    result = run_offline(ros_executable, '--config', str(repo_root / 'config/paper_mission.yaml'),
                         '--seed', '7', '--out', str(tmp_path), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    a, b = np.load(first / 'history.npz'), np.load(tmp_path / 'history.npz')
    np.testing.assert_array_equal(a['step_position'], b['step_position'])


BAD_CONFIGS = [
    ('smc_guidance_node', 'mass: 1.0', 'mass: -1.0', 'smc_guidance_node.mass: expected'),
    ('waypoint_manager_node', 'detection_radius: 0.5', 'detection_radius: 0.0',
     'waypoint_manager_node.detection_radius: expected'),
    ('/**', 'sampling_time: 0.1 ', 'sampling_time: 0.0 ', 'sampling_time: expected'),
    ('smc_guidance_node', 'convergence_steps: [60, 60, 60]', 'convergence_steps: [60, 0, 60]',
     'smc_guidance_node.convergence_steps: expected'),
    ('smc_guidance_node', 'disturbance_force_min: [-0.2, -0.2, -0.15]',
     'disturbance_force_min: [0.3, -0.2, -0.15]',
     'smc_guidance_node.disturbance_force_min: expected <= disturbance_force_max'),
    ('quad_sim_node', 'inertia: [0.0171, 0.0171, 0.0286]', 'inertia: [0.0171, -0.0171, 0.0286]',
     'quad_sim_node.inertia: expected'),
    ('quad_sim_node', 'mass: 1.0', 'mass: .nan', 'quad_sim_node.mass: expected'),
    ('quad_sim_node', 'position_noise_std: [0.0, 0.0, 0.0]',
     'position_noise_std: [0.0, -0.01, 0.0]', 'quad_sim_node.position_noise_std: expected'),
    ('waypoint_manager_node', 'waypoints: [', 'waypoints: [] #',
     'waypoint_manager_node.waypoints: expected a non-empty list'),
    ('file', 'quad_sim_node:', 'quad_sim_node: [', 'malformed YAML at line'),
]


@pytest.mark.parametrize('section, old, new, message', BAD_CONFIGS,
                         ids=[c[3].split(':')[0] + '-' + c[2].split(':')[0] for c in BAD_CONFIGS])
def test_invalid_config_is_refused_in_one_line(ros_executable, repo_root, tmp_path,
                                               section, old, new, message):
    text = (repo_root / 'config/paper_mission.yaml').read_text()
    start = 0 if section == 'file' else text.index(f'{section}:\n')
    assert old in text[start:], 'the test edits a line that must exist in the paper config'
    bad = tmp_path / 'bad.yaml'
    bad.write_text(text[:start] + text[start:].replace(old, new, 1))
    result = run_offline(ros_executable, '--config', str(bad), '--out', str(tmp_path / 'o'),
                         cwd=tmp_path)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith('offline_runner: error: ') and message in lines[0]
    assert 'Traceback' not in result.stderr
    assert not (tmp_path / 'o').exists()  # refused before anything ran


def test_missing_config_file(ros_executable, tmp_path):
    result = run_offline(ros_executable, '--config', str(tmp_path / 'none.yaml'), cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().endswith('none.yaml: cannot read the file (No such file or '
                                          'directory)')


def test_unwritable_output_folder(ros_executable, repo_root, tmp_path):
    blocker = tmp_path / 'file'
    blocker.write_text('')
    result = run_offline(ros_executable, '--config', str(repo_root / 'config/paper_mission.yaml'),
                         '--out', str(blocker / 'sub'), cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().startswith('offline_runner: error: --out ')
    assert len(result.stderr.strip().splitlines()) == 1
