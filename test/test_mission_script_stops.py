"""
Every way run_mission.sh can end stops what it started.

Ctrl-C (SIGINT), SIGTERM, SIGHUP, SIGPIPE sent mid-flight, its output read by ``head -3``, the
reader of its output gone while SIGPIPE is ignored, and its terminal closed: each time the
script stops every node, the recorder last (its bag closed: rosbags and the mcap reader read it
whole), and exits 128 + the signal's number (141 when the output is gone); no process of the
run is left when it has exited.
"""

from __future__ import annotations

import os
from pathlib import Path
import pty
import re
import signal
import subprocess
import sys

from mcap.reader import make_reader
import pytest
from rosbags.rosbag2 import Reader

from support.processes import environment_values, LoggedProcess, logs, wait_for_file_text

FLIGHT_TIMEOUT_S = 300.0  # w1 comes ~10 s into a lockstep run on 2 cores; generous for CI load
STOP_TIMEOUT_S = 120.0    # stopping takes a few s (the recorder's drain); generous for load
CASE_MARK = 'QUAD_TEST_CASE'   # conftest.py's mark of the running test, inherited by its processes


def mission_args(repo_root: Path, out: Path) -> list[str]:
    return [str(repo_root / 'scripts/run_mission.sh'), '--seed', '0', '--out', str(out)]


def in_flight(out: Path) -> bool:
    """Wait until the mission flies: w1 detected (every node up, the recorder recording)."""
    return wait_for_file_text(out / 'logs/waypoint_manager_node.log', 'w1 detected',
                              FLIGHT_TIMEOUT_S)


def processes_left() -> dict[int, str]:
    """Return the live processes this test started (they carry its mark), by command line."""
    mark = os.environ[CASE_MARK].rsplit(':', 1)[-1]
    left = {}
    for pid, value in environment_values(CASE_MARK).items():
        if pid != os.getpid() and mark in value.split(':'):
            try:
                left[pid] = Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode()
            except OSError:   # gone meanwhile
                pass
    return left


def assert_bag_closed_and_readable(bag: Path) -> None:
    """
    Assert that the recorder finished the bag.

    metadata.yaml counts what rosbags reads, and the MCAP file ends with its summary (a
    recorder killed before closing leaves neither).
    """
    [mcap_file] = bag.glob('*.mcap')
    with mcap_file.open('rb') as stream:
        assert make_reader(stream).get_summary() is not None, f'{mcap_file}: no summary'
    with Reader(bag) as reader:
        read = sum(1 for _ in reader.messages())
        assert read == reader.message_count, (read, reader.message_count)


def last_log_time(log: Path) -> float:
    """Return the ROS time stamp (wall s) of the last line a node's log holds."""
    return float(re.findall(r'^\[\w+\] \[(\d+\.\d+)\]', log.read_text(), re.M)[-1])


def assert_recorder_stopped_last(out: Path) -> None:
    """Assert that the recorder's last line (its bag closed) follows every node's last line."""
    logs_dir = out / 'logs'
    others = {log.name: last_log_time(log) for log in logs_dir.glob('*.log')
              if log.name != 'mcap_recorder.log'}
    recorder = last_log_time(logs_dir / 'mcap_recorder.log')
    assert len(others) == 3 and all(t < recorder for t in others.values()), (others, recorder)


def assert_stopped_cleanly(status: int | None, expected: int, out: Path, output: str) -> None:
    assert status == expected, output
    assert processes_left() == {}, output
    assert_bag_closed_and_readable(out / 'bag')
    assert 'stopping the run' in output and 'Traceback' not in output, output


@pytest.mark.parametrize('sig, why', [
    (signal.SIGINT, 'interrupted (SIGINT)'),
    (signal.SIGTERM, 'terminated (SIGTERM)'),
    (signal.SIGHUP, 'hung up (SIGHUP'),
    (signal.SIGPIPE, 'output gone (SIGPIPE)'),
], ids=['SIGINT', 'SIGTERM', 'SIGHUP', 'SIGPIPE'])
def test_a_signal_mid_flight_stops_every_node(repo_root, tmp_path, sig, why):
    out = tmp_path / 'run'
    env = dict(os.environ)
    env.pop('ROS_DOMAIN_ID', None)   # the script picks a free one of its own
    mission = LoggedProcess('run_mission.sh', mission_args(repo_root, out), env)
    try:
        assert in_flight(out), logs(mission)
        mission.proc.send_signal(sig)
        status = mission.wait(STOP_TIMEOUT_S)
        assert f'run_mission.sh: {why}' in mission.log, logs(mission)
        assert_stopped_cleanly(status, 128 + sig, out, logs(mission))
        assert_recorder_stopped_last(out)
    finally:
        mission.kill()


def test_output_read_by_head_stops_the_run(repo_root, tmp_path):
    """
    Stop the run when ``run_mission.sh | head -3`` closes the pipe.

    head exits after three lines; the script's next line meets a closed pipe (SIGPIPE), as
    soon as the nodes start.
    """
    out = tmp_path / 'run'
    env = dict(os.environ)
    env.pop('ROS_DOMAIN_ID', None)
    result = subprocess.run(
        ['bash', '-c', '"$@" | head -3; exit "${PIPESTATUS[0]}"', 'bash',
         *mission_args(repo_root, out)], capture_output=True, text=True, env=env,
        timeout=STOP_TIMEOUT_S)
    output = result.stdout + result.stderr
    assert len(result.stdout.splitlines()) == 3, output
    assert 'run_mission.sh: output gone' in result.stderr, output
    assert_stopped_cleanly(result.returncode, 128 + signal.SIGPIPE, out, output)


def test_output_gone_with_sigpipe_ignored_stops_the_run(repo_root, tmp_path):
    """
    Stop the run when the reader of its stdout exits, SIGPIPE ignored.

    The reader exits mid-flight, and SIGPIPE is ignored (as some supervisors start their
    children): no signal comes, and the script writes nothing until the mission ends, yet it
    notices at once and stops.
    """
    out = tmp_path / 'run'
    env = dict(os.environ)
    env.pop('ROS_DOMAIN_ID', None)
    stderr_path = tmp_path / 'stderr.txt'
    with stderr_path.open('w') as stderr:
        # restore_signals=False: the script inherits this Python's SIG_IGN for SIGPIPE.
        mission = subprocess.Popen(mission_args(repo_root, out), stdout=subprocess.PIPE,
                                   stderr=stderr, env=env, restore_signals=False)
    try:
        assert in_flight(out), stderr_path.read_text()
        mission.stdout.close()   # the reader is gone
        status = mission.wait(STOP_TIMEOUT_S)
        output = stderr_path.read_text()
        assert 'run_mission.sh: output gone (its reader exited)' in output, output
        assert_stopped_cleanly(status, 128 + signal.SIGPIPE, out, output)
    finally:
        if mission.poll() is None:
            mission.kill()
            mission.wait()


def test_closed_terminal_stops_the_run(repo_root, tmp_path):
    """
    Stop the run when its terminal closes.

    The script runs in a terminal (a pty it has as controlling terminal) that closes, as when
    a terminal window is closed or an ssh session drops: the kernel hangs the terminal up and
    sends SIGHUP; the script's output is gone too.
    """
    out = tmp_path / 'run'
    env = dict(os.environ)
    env.pop('ROS_DOMAIN_ID', None)
    master, slave = pty.openpty()
    # A session leader takes the pty (its stdin) as controlling terminal, then becomes the
    # script, as a login shell running it would.
    take_terminal = ('import fcntl, os, sys, termios; fcntl.ioctl(0, termios.TIOCSCTTY, 0); '
                     'os.execv(sys.argv[1], sys.argv[1:])')
    mission = subprocess.Popen([sys.executable, '-c', take_terminal,
                                *mission_args(repo_root, out)], stdin=slave, stdout=slave,
                               stderr=slave, env=env, start_new_session=True)
    os.close(slave)
    os.set_blocking(master, False)

    def shown() -> str:   # what the terminal shows so far (a few lines: the pty holds them)
        data = b''
        try:
            while chunk := os.read(master, 4096):
                data += chunk
        except OSError:   # nothing more to read now
            pass
        return data.decode(errors='replace')
    try:
        assert in_flight(out), shown()
        output = shown()
        os.close(master)   # the terminal closes
        status = mission.wait(STOP_TIMEOUT_S)
        assert_bag_closed_and_readable(out / 'bag')
        assert status == 128 + signal.SIGHUP, output
        assert processes_left() == {}, output
    finally:
        if mission.poll() is None:
            mission.kill()
            mission.wait()
