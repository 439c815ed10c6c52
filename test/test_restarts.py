"""
A loop node killed mid-mission (SIGKILL) and started again: the mission resumes and completes.

One that stays away ends the run after the grace period, named; a killed recorder stops the run,
and what it wrote is analysed.

Each test flies the paper mission with ``scripts/run_mission.sh`` (lockstep unless said),
kills one node by the pid the script printed, and starts it again with the command the
script printed for it, as a user would.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import re
import signal
import time

from mcap_bag.bag_reading import read_topics
import pytest
from quad_common import topics
from quad_common.shared_params import ATTITUDE_RATE
from support.processes import LoggedProcess, logs

RUN_TIMEOUT_S = 400.0  # a lockstep mission takes ~10-20 s on 2 cores; generous for CI load
PAPER_DETECTIONS_S = [6.1, 12.1, 18.1, 24.2, 30.2]   # seed 0, undisturbed (README figures)
STEP_NS = round(1e9 / ATTITUDE_RATE.default)   # the paper config's attitude step (PD states)


@pytest.fixture
def launch():
    """
    Return a launcher of LoggedProcesses, each stopped (SIGINT, then SIGKILL) at teardown.

    Called as ``launch(name, args, env)``.

    The last launched first (a restarted node before the mission script).
    """
    started: list[LoggedProcess] = []

    def start(name: str, args: list, env: dict) -> LoggedProcess:
        started.append(LoggedProcess(name, args, env))
        return started[-1]
    yield start
    for process in reversed(started):
        if process.interrupt(60) is None:
            process.kill()


def start_mission(launch, repo_root: Path, env: dict, out: Path, *args) -> LoggedProcess:
    return launch('run_mission.sh', [repo_root / 'scripts/run_mission.sh', '--seed', '0',
                                     '--out', out, *args], env)


def start_again(launch, mission: LoggedProcess, node: str) -> LoggedProcess:
    """Start ``node`` with the command the script printed for it, as a user would."""
    return launch(node, ['bash', '-c', f'exec env {restart_command(mission, node)}'],
                  os.environ)


def wait_for_log(path: Path, text: str, timeout: float) -> bool:
    """Wait until the node log ``path`` holds ``text``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text(errors='replace'):
            return True
        time.sleep(0.05)
    return False


def kill_node(mission: LoggedProcess, node: str) -> None:
    """SIGKILL the node the script started (its pid from the script's output)."""
    [pid] = re.findall(rf'started {node}, pid (\d+)', mission.log)
    os.kill(int(pid), signal.SIGKILL)


def restart_command(mission: LoggedProcess, node: str) -> str:
    """
    Return the command the script printed for starting ``node`` again.

    It follows the node's exit status: 137, SIGKILL, or 'unknown' where bash's wait lost it
    (run_mission.sh's leader_status).
    """
    assert mission.wait_for_line(f'{node} exited (status ', 20), logs(mission)
    lines = mission.lines
    at = next(i for i, line in enumerate(lines) if f'{node} exited (status ' in line)
    assert re.search(rf'{node} exited \(status (137|unknown),', lines[at]), lines[at]
    deadline = time.monotonic() + 5
    while len(mission.lines) <= at + 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    return mission.lines[at + 1].strip()


def detections(out: Path) -> list[float]:
    metrics = json.loads((out / 'metrics.json').read_text())
    return [w['detected_time_s'] for w in metrics['waypoints']]


@pytest.mark.parametrize('node', ['smc_guidance_node', 'waypoint_manager_node'])
def test_killed_node_started_again_resumes_the_mission(launch, repo_root, ros_env, tmp_path,
                                                       node):
    out = tmp_path / 'run'
    mission = start_mission(launch, repo_root, ros_env, out)
    assert wait_for_log(out / 'logs/waypoint_manager_node.log', 'w2 detected', RUN_TIMEOUT_S), \
        logs(mission)
    kill_node(mission, node)
    restarted = start_again(launch, mission, node)
    assert mission.wait(RUN_TIMEOUT_S) == 0, logs(mission, restarted)
    assert 'mission COMPLETED' in mission.log
    assert f'{node} exited during the run and came back' in mission.log
    found = detections(out)
    assert len(found) == 5 and None not in found, found
    if node == 'waypoint_manager_node':
        # The trajectory is untouched (the guidance never noticed; lockstep waited), so the
        # detections are those of the undisturbed flight, tick for tick.
        assert found == pytest.approx(PAPER_DETECTIONS_S, abs=1e-9)
        assert re.search(r'resuming the mission kept in .*: detected w1 at 6\.10 s, '
                         r'w2 at 12\.10 s; active w3', restarted.log), logs(restarted)
    else:
        assert 'started mid-mission at t = ' in restarted.log, logs(restarted)
        assert 'a fresh reaching phase from where the vehicle is' in restarted.log
        assert found[:2] == pytest.approx(PAPER_DETECTIONS_S[:2], abs=1e-9)


def test_node_that_stays_away_ends_the_run_after_the_grace_period(launch, repo_root, ros_env,
                                                                  tmp_path):
    config = tmp_path / 'short_grace.yaml'
    text = (repo_root / 'config/paper_mission.yaml').read_text()
    config.write_text(text.replace('peer_grace_period: 30.0', 'peer_grace_period: 4.0')
                      .replace('peer_timeout: 3.0', 'peer_timeout: 1.0'))
    out = tmp_path / 'run'
    mission = start_mission(launch, repo_root, ros_env, out, '--config', config)
    assert wait_for_log(out / 'logs/waypoint_manager_node.log', 'w1 detected', RUN_TIMEOUT_S), \
        logs(mission)
    kill_node(mission, 'smc_guidance_node')
    killed_at = time.monotonic()
    assert mission.wait(RUN_TIMEOUT_S) == 3, logs(mission)
    assert ('run_mission.sh: error: smc_guidance_node did not come back within 4 s: '
            'the run was stopped') in mission.log
    assert time.monotonic() - killed_at > 4.0   # it did wait the grace period
    sim_log = (out / 'logs/inner_loop.log').read_text()   # the simulator and the PD composed
    assert 'giving up after 4 s of wall time' in sim_log, sim_log
    assert (out / 'bag/metadata.yaml').exists()   # the bag was closed all the same


def test_real_time_run_holds_level_without_guidance_and_the_bag_shows_the_gap(
        launch, repo_root, ros_env, tmp_path):
    """
    Check what the run did around the gap, in sim time and in order.

    However loaded the machine: the last setpoint A of the killed guidance, the PD's hold from A +
    0.51 s (timeout 0.5 s), hover wrenches until the restarted guidance's first tick M, the PD
    taking its setpoints at B >= M, and the bag summary's span A + 0.1 . M - 0.1 s without
    setpoints.
    """
    # 60 s of sim time at most (not 120): undisturbed the mission completes at 33.3 s (README);
    # the restart adds the hold and a new reaching phase, and a run that crashed ends sooner
    config = tmp_path / 'shorter.yaml'
    text = (repo_root / 'config/paper_mission.yaml').read_text()
    assert 'max_duration: 120.0 ' in text
    config.write_text(text.replace('max_duration: 120.0 ', 'max_duration: 60.0 '))
    out = tmp_path / 'run'
    # Wall-clock pace (x1): the restarted guidance's setpoints come later the busier the
    # machine; x1 keeps the latency low (README, "Real-time mode and latency").
    # The guidance in a process of its own, to be killed (real time defaults to the stack).
    mission = start_mission(launch, repo_root, ros_env, out, '--realtime', '1',
                            '--compose', 'inner-loop', '--config', config)
    assert wait_for_log(out / 'logs/waypoint_manager_node.log', 'w1 detected', RUN_TIMEOUT_S), \
        logs(mission)
    kill_node(mission, 'smc_guidance_node')
    pd_log = out / 'logs/inner_loop.log'   # the PD's lines (composed with the simulator)
    assert wait_for_log(pd_log, 'holding a level attitude at hover thrust 9.81 N', 30), \
        logs(mission)
    restarted = start_again(launch, mission, 'smc_guidance_node')
    # Whether the mission then completes depends on the restarted guidance's setpoint latency,
    # that is on the machine's load (60 ms of sim time already crash it): exit 0 or 1 (not
    # completed); the lockstep restart test above checks the resumed flight itself.
    status = mission.wait(RUN_TIMEOUT_S)
    text = pd_log.read_text(errors='replace')
    assert status in (0, 1), logs(mission, restarted) + '\n--- inner_loop log:\n' + text
    assert 'smc_guidance_node exited during the run and came back' in mission.log
    hold = re.search(r'no setpoints since t = (\d+\.\d+) s \(timeout 0\.5 s\): holding a level '
                     r'attitude at hover thrust 9\.81 N from t = (\d+\.\d+) s', text)
    back = re.search(r'setpoints back at t = (\d+\.\d+) s: failsafe hold of', text)
    mid = re.search(r'started mid-mission at t = (\d+\.\d+) s', restarted.log)
    assert hold and back and mid, text + logs(restarted)
    pd_last_ns, hold_ns, back_ns, first_ns = (
        round(float(v) * 1e9) for v in (*hold.groups(), back.group(1), mid.group(1)))
    assert hold_ns == pd_last_ns + 500_000_000 + STEP_NS   # the first state > 0.5 s after it
    assert pd_last_ns < hold_ns < first_ns <= back_ns, (pd_last_ns, hold_ns, first_ns, back_ns)
    bag = read_topics(out / 'bag', (topics.THRUST_SETPOINT, topics.WRENCH_COMMAND))
    ticks = [r.log_time_ns for r in bag[topics.THRUST_SETPOINT]]
    # The killed guidance's last setpoint in the bag: the PD's last one, or the tick after it
    # if the SIGKILL came between its delivery to the recorder and to the PD.
    last_ns = max(t for t in ticks if t < first_ns)
    assert last_ns in (pd_last_ns, pd_last_ns + 100_000_000), (last_ns, pd_last_ns)
    wrench = {r.log_time_ns: r.message.wrench.force.z for r in bag[topics.WRENCH_COMMAND]}
    held = [f for t, f in wrench.items() if hold_ns <= t < first_ns]
    assert held and all(f == 9.81 for f in held), held  # hover_thrust from the hold on
    assert wrench[hold_ns - STEP_NS] != 9.81             # ... not before: the last setpoint
    # The summary lists the spans without setpoints (on a busy machine also ticks missed at the
    # start, or while the restarted node's subscriptions match); one is the time it was away.
    listed = re.search(r'/guidance/thrust_setpoint: none from (.+?) s '
                       r'\(real time: a node was away\)', mission.log)
    assert listed, mission.log
    spans = [(float(a), float(b)) for a, b in re.findall(r'(\d+\.\d+) to (\d+\.\d+)',
                                                         listed.group(1))]
    away = ((last_ns + 100_000_000) / 1e9, (first_ns - 100_000_000) / 1e9)  # ticks between
    assert any(a == pytest.approx(away[0], abs=1e-6) and b == pytest.approx(away[1], abs=1e-6)
               for a, b in spans), (spans, away)


def test_killed_recorder_stops_the_run_and_its_bag_is_analysed(launch, repo_root, ros_env,
                                                               tmp_path):
    out = tmp_path / 'run'
    mission = start_mission(launch, repo_root, ros_env, out)
    assert wait_for_log(out / 'logs/waypoint_manager_node.log', 'w2 detected', RUN_TIMEOUT_S), \
        logs(mission)
    kill_node(mission, 'mcap_recorder')
    assert mission.wait(RUN_TIMEOUT_S) == 1, logs(mission)
    assert ('run_mission.sh: error: mcap_recorder exited (status 137): the bag is '
            'incomplete; stopping the run') in mission.log
    assert 'mission NOT completed' in mission.log
    assert 'analyze: warning:' in mission.log and 'Traceback' not in mission.log
    assert detections(out)[0] == pytest.approx(PAPER_DETECTIONS_S[0], abs=1e-9)
