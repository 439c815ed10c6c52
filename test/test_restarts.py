"""
A loop node killed mid-mission (SIGKILL) and started again: the mission resumes and completes.

It does so in lockstep and in real time (where the PD holds the vehicle meanwhile); one that
stays away ends the run after the grace period, named; a killed recorder stops the run, and
what it wrote is analysed.

Each test flies the paper mission with ``scripts/run_mission.sh`` as it is by default
(lockstep unless said, the inner loop composed), kills one node as the docs tell a user to
(SIGKILL to the process group the script printed for it) and starts it again with the command
the script printed for it, as a user would.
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
from support.environment import caller_environment
from support.processes import LoggedProcess, logs, wait_for_file_text
from support.waiting import wait_until

RUN_TIMEOUT_S = 400.0  # a lockstep mission takes ~10-20 s on 2 cores; generous for CI load
PAPER_DETECTIONS_S = [6.1, 12.1, 18.1, 24.2, 30.2]   # seed 0, undisturbed (README figures)
STEP_NS = round(1e9 / ATTITUDE_RATE.default)   # the paper config's attitude step (PD states)
WAYPOINT_LOG = 'logs/waypoint_manager_node.log'   # in the run folder: its detections
# A line the script or a node prints right after an event the test waited for (a start, an
# exit, a resume): it comes within a second idle; generous for a loaded 2-core machine.
LINE_TIMEOUT_S = 60.0
# wall s: the grace period of the test of a node that stays away. It bounds the start too (the
# simulator gives up on a graph not ready this long after its creation: ~2 s idle, the four
# nodes' discovery under load takes longer), so it is a generous bound, not a short one.
SHORT_GRACE_S = 20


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
                  caller_environment())


def kill_node(mission: LoggedProcess, node: str) -> None:
    """
    SIGKILL the node's process group, by the number the script printed for it (waited for.

    The script's line can reach us after what its nodes wrote).
    """
    assert mission.wait_for_line(f'started {node}, pid ', LINE_TIMEOUT_S), logs(mission)
    [group] = re.findall(rf'started {node}, pid \d+ \(process group (\d+)', mission.log)
    os.killpg(int(group), signal.SIGKILL)


def restart_command(mission: LoggedProcess, node: str) -> str:
    """
    Return the command the script printed for starting ``node`` again.

    It follows the node's exit status: 137, SIGKILL, or 'unknown' where bash's wait lost it
    (run_mission.sh's leader_status).
    """
    assert mission.wait_for_line(f'{node} exited (status ', LINE_TIMEOUT_S), logs(mission)
    lines = mission.lines
    at = next(i for i, line in enumerate(lines) if f'{node} exited (status ' in line)
    assert re.search(rf'{node} exited \(status (137|unknown),', lines[at]), lines[at]
    lines = wait_until(lambda: mission.lines, lambda got: len(got) > at + 1, LINE_TIMEOUT_S)
    assert len(lines) > at + 1, logs(mission)
    return lines[at + 1].strip()


def detections(out: Path) -> list[float]:
    metrics = json.loads((out / 'metrics.json').read_text())
    return [w['detected_time_s'] for w in metrics['waypoints']]


@pytest.mark.parametrize('node', ['smc_guidance_node', 'waypoint_manager_node'])
def test_killed_node_started_again_resumes_the_mission(launch, repo_root, ros_env, tmp_path,
                                                       node):
    out = tmp_path / 'run'
    mission = start_mission(launch, repo_root, ros_env, out)
    assert wait_for_file_text(out / WAYPOINT_LOG, 'w2 detected', RUN_TIMEOUT_S), \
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
        assert restarted.wait_for_line('resuming the mission kept in ', LINE_TIMEOUT_S), \
            logs(restarted)
        assert re.search(r'resuming the mission kept in .*: detected w1 at 6\.10 s, '
                         r'w2 at 12\.10 s; active w3', restarted.log), logs(restarted)
    else:
        assert restarted.wait_for_line('started mid-mission at t = ', LINE_TIMEOUT_S), \
            logs(restarted)
        assert 'a fresh reaching phase from where the vehicle is' in restarted.log
        assert found[:2] == pytest.approx(PAPER_DETECTIONS_S[:2], abs=1e-9)


def test_node_that_stays_away_ends_the_run_after_the_grace_period(launch, repo_root, ros_env,
                                                                  tmp_path):
    config = tmp_path / 'short_grace.yaml'
    text = (repo_root / 'config/paper_mission.yaml').read_text()
    config.write_text(text.replace('peer_grace_period: 30.0',
                                   f'peer_grace_period: {SHORT_GRACE_S}.0')
                      .replace('peer_timeout: 3.0', 'peer_timeout: 1.0'))
    out = tmp_path / 'run'
    mission = start_mission(launch, repo_root, ros_env, out, '--config', config)
    assert wait_for_file_text(out / WAYPOINT_LOG, 'w1 detected', RUN_TIMEOUT_S), \
        logs(mission)
    kill_node(mission, 'smc_guidance_node')
    killed_at = time.monotonic()
    assert mission.wait(RUN_TIMEOUT_S) == 3, logs(mission)
    assert (f'run_mission.sh: error: smc_guidance_node did not come back within '
            f'{SHORT_GRACE_S} s: the run was stopped') in mission.log
    assert time.monotonic() - killed_at > SHORT_GRACE_S   # it did wait the grace period
    sim_log = (out / 'logs/inner_loop.log').read_text()   # the simulator and the PD composed
    assert f'giving up after {SHORT_GRACE_S} s of wall time' in sim_log, sim_log
    assert (out / 'bag/metadata.yaml').exists()   # the bag was closed all the same


def test_real_time_guidance_killed_the_pd_holds_and_its_restart_completes_the_mission(
        launch, repo_root, ros_env, tmp_path):
    """
    Kill the guidance in real time as the docs say, restart it: the mission completes.

    What a user watching live does (docs/failure_behaviour.md): in real time x1, the default
    composition, SIGKILL the guidance's process group; the PD holds the vehicle; start the
    guidance again with the printed command: the mission completes. And what the run did
    around the gap, in sim time and in order, however loaded the machine: the last setpoint A
    of the killed guidance, the PD's hold from A + 0.5 s + one step (timeout 0.5 s), hover
    wrenches until the restarted guidance's first tick M, the PD taking its setpoints at
    B >= M, and the bag summary's span A + 0.1 .. M - 0.1 s without setpoints.
    """
    out = tmp_path / 'run'
    mission = start_mission(launch, repo_root, ros_env, out, '--realtime', '1')
    assert wait_for_file_text(out / WAYPOINT_LOG, 'w1 detected', RUN_TIMEOUT_S), \
        logs(mission)
    assert 'compose inner-loop' in mission.log, logs(mission)   # the default composition
    kill_node(mission, 'smc_guidance_node')
    pd_log = out / 'logs/inner_loop.log'   # the PD's lines (composed with the simulator)
    assert wait_for_file_text(pd_log, 'holding a level attitude at hover thrust 9.81 N', 30), \
        logs(mission)
    restarted = start_again(launch, mission, 'smc_guidance_node')
    status = mission.wait(RUN_TIMEOUT_S)
    text = pd_log.read_text(errors='replace')
    assert status == 0, logs(mission, restarted) + '\n--- inner_loop log:\n' + text
    assert 'mission COMPLETED' in mission.log
    assert 'smc_guidance_node exited during the run and came back' in mission.log
    found = detections(out)
    assert len(found) == 5 and None not in found, found
    assert restarted.wait_for_line('started mid-mission at t = ', LINE_TIMEOUT_S), \
        logs(restarted)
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
    assert wait_for_file_text(out / WAYPOINT_LOG, 'w2 detected', RUN_TIMEOUT_S), \
        logs(mission)
    kill_node(mission, 'mcap_recorder')
    assert mission.wait(RUN_TIMEOUT_S) == 1, logs(mission)
    assert ('run_mission.sh: error: mcap_recorder exited (status 137): the bag is '
            'incomplete; stopping the run') in mission.log
    assert 'mission NOT completed' in mission.log
    assert 'analyze: warning:' in mission.log and 'Traceback' not in mission.log
    assert detections(out)[0] == pytest.approx(PAPER_DETECTIONS_S[0], abs=1e-9)
