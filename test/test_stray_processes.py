"""
run_mission.sh leaves nothing of a run behind: a process started with the run's mark.

(``QUAD_MISSION_RUN``, which every node command carries) that still runs once the nodes are stopped
is named on stderr and stopped, by SIGKILL when it ignores SIGINT.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

from support.environment import caller_environment
from support.processes import environment_values

MARK = 'QUAD_MISSION_RUN'
FIND_MARK_WITHIN_S = 60.0   # the script starts its nodes within seconds; a loaded VM is slower


def run_mark(script_pid: int) -> str | None:
    """
    Return the mark of the run of ``script_pid`` (it begins with that pid).

    From a node's environment, or None while no node of it is up.
    """
    return next((value for value in environment_values(MARK).values()
                 if value.startswith(f'{script_pid}-')), None)


def test_a_marked_process_that_outlives_the_nodes_is_named_and_stopped(repo_root, tmp_path):
    env = caller_environment()
    env.pop('ROS_DOMAIN_ID', None)
    mission = subprocess.Popen([str(repo_root / 'scripts/run_mission.sh'), '--seed', '0',
                                '--out', str(tmp_path / 'run')], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, env=env)
    stray = None
    try:
        deadline = time.monotonic() + FIND_MARK_WITHIN_S
        mark = run_mark(mission.pid)
        while mark is None and time.monotonic() < deadline and mission.poll() is None:
            time.sleep(0.1)
            mark = run_mark(mission.pid)
        assert mark is not None, f'no process carries {MARK} of run {mission.pid}'
        # A process of the run that no node stop reaches (its own session) and that
        # ignores SIGINT: only the sweep's SIGKILL ends it.
        stray = subprocess.Popen(
            [sys.executable, '-c', 'import signal, time; '
             'signal.signal(signal.SIGINT, signal.SIG_IGN); time.sleep(600)'],
            env={**env, MARK: mark}, start_new_session=True)
        out, err = mission.communicate(timeout=300)
        assert mission.returncode == 0, out + err
        assert f'pid {stray.pid} still ran after its node was stopped' in err, err
        # The sweep waits 5 s for SIGINT, then kills: gone by the time the script exits.
        assert stray.wait(timeout=10) == -signal.SIGKILL
    finally:
        for process in (mission, stray):
            if process is not None and process.poll() is None:
                process.kill()
                process.wait()
