"""scripts/run_mission.sh refuses bad input before any node starts: one line, exit 2."""

from __future__ import annotations

import subprocess

import pytest

from support.environment import caller_environment


def run_script(repo_root, *args, cwd):
    env = caller_environment()
    env.pop('ROS_DOMAIN_ID', None)
    return subprocess.run([str(repo_root / 'scripts/run_mission.sh'), *args],
                          capture_output=True, text=True, env=env, cwd=cwd, timeout=120)


def bad_config(tmp_path, repo_root):
    text = (repo_root / 'config/paper_mission.yaml').read_text()
    path = tmp_path / 'bad.yaml'
    path.write_text(text.replace('detection_radius: 0.5', 'detection_radius: -1.0', 1))
    return path


@pytest.mark.parametrize('make_args, message', [
    (lambda tmp, root: ['--config', str(tmp / 'missing.yaml')], 'no such file'),
    (lambda tmp, root: ['--config', str(bad_config(tmp, root))],
     'waypoint_manager_node.detection_radius: expected a finite number > 0'),
    (lambda tmp, root: ['--seed', 'abc'], "--seed: expected an integer >= 0, got 'abc'"),
    (lambda tmp, root: ['--realtime', '0'], '--realtime: expected a factor > 0'),
    (lambda tmp, root: ['--compose', 'threads'],
     "--compose: expected stack, inner-loop or none, got 'threads'"),
    (lambda tmp, root: ['--colour', 'red'], "unknown argument '--colour'"),
    (lambda tmp, root: ['--out', str(tmp / 'file' / 'run')], 'cannot write there'),
], ids=['missing-config', 'invalid-config', 'bad-seed', 'bad-realtime', 'bad-compose',
        'unknown-arg', 'unwritable-out'])
def test_bad_input_is_refused_before_any_node_starts(repo_root, tmp_path, make_args, message):
    (tmp_path / 'file').write_text('')  # a file where the output folder should go
    result = run_script(repo_root, *make_args(tmp_path, repo_root), cwd=tmp_path)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert 'Traceback' not in result.stderr
    assert 'domain' not in result.stdout  # no node was started


def test_existing_non_empty_output_is_never_overwritten(repo_root, tmp_path):
    out = tmp_path / 'run'
    out.mkdir()
    (out / 'keep.txt').write_text('earlier results')
    result = run_script(repo_root, '--out', str(out), cwd=tmp_path)
    assert result.returncode == 2
    assert 'exists and is not empty' in result.stderr
    assert (out / 'keep.txt').read_text() == 'earlier results'
