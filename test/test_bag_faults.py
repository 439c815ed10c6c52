"""
The bag is never lost: a recorder stopped mid-mission finishes its bag.

One killed leaves every completed chunk readable, and ``analyze`` and ``bag_replay`` use what is
there.

One lockstep paper mission (seed 3) is flown with four recorders (support.mission_graph):
``reference`` records all of it and gets SIGINT at the end, as run_mission.sh does. When w1 is
detected (6.1 s of sim time) ``sigint`` gets Ctrl-C while messages keep coming: it drains
(up to 5 s of wall time) and finishes its bag. When w3 is detected (18.1 s) the graph is
frozen (SIGSTOP of the simulator: in lockstep nothing more is published; a drain still
running ends here); ``sigterm`` gets SIGTERM and drains, ``sigkill`` is killed once it has
taken everything sent to it (the sigterm bag is then exactly what it had received); the graph
flies on to the end. Then random files go through the ``analyze`` and ``bag_replay``
executables.
"""

from __future__ import annotations

from collections import Counter, defaultdict
import json
from pathlib import Path
import signal
import subprocess

from hypothesis import given, HealthCheck, settings, strategies as st
from mcap.reader import make_reader
from mcap_bag import bag_format
from mcap_bag.bag_reader import MCAP_MAGIC, open_bag
from mcap_bag.bag_writer import DEFAULT_CHUNK_SIZE, MESSAGE_RECORD_OVERHEAD
from mcap_bag.mcap_recorder import DRAIN_QUIET_S
from mission_analysis.bag_messages import WANTED
from mission_analysis.figures import FIGURES
import pytest
from quad_common import topics
from rosbags.rosbag2 import Reader
from support.mission_graph import MissionGraph, replay
from support.processes import logs

SEED = 3
CONFIG = 'config/paper_mission.yaml'
RECORDERS = ('reference', 'sigterm', 'sigkill', 'sigint')
TICK_NS = 100_000_000           # T of the paper config: the tick messages come every T
# Wall-clock bounds on the fixture's events, generous for a loaded 2-core machine (the flight
# ran at 0.73x real time with both cores kept busy; idle it is several times faster).
DETECTION_TIMEOUT_S = 120.0     # from the start to w1, and from w1 to w3
DRAIN_TIMEOUT_S = 30.0          # a stopped recorder drains (DRAIN_QUIET_S) and closes its bag
IDLE_TIMEOUT_S = 10.0           # the sigkill recorder takes what the frozen graph sent
FLIGHT_END_TIMEOUT_S = 120.0    # from the resume to the mission's end
# The recorders stopped on purpose stay away from the simulator's graph till the end: sigint
# from w1 on, through the w3 wait, both drains, the idle wait and the rest of the flight. The
# simulator's grace period for a missing node covers all of that (the sum of the test's own
# bounds), so the flight's pace never decides the run's end: if the flight is too slow, one of
# the bounds above fails the test, named, instead of the simulator giving up (exit 3) once
# 30 s of wall time (the config's default) have passed. The same holds for the wait on the
# wrench of the step the simulator was frozen in: the freeze lasts the drains and the idle wait.
PEER_GRACE_S = DETECTION_TIMEOUT_S + 2 * DRAIN_TIMEOUT_S + IDLE_TIMEOUT_S + FLIGHT_END_TIMEOUT_S


def one_recorder_each(base: Path) -> dict[str, Path]:
    return {f'recorder_{name}': base / name for name in RECORDERS}


@pytest.fixture(scope='module')
def mission(repo_root, ros_executable, new_ros_env, tmp_path_factory):
    base = tmp_path_factory.mktemp('bag_faults')
    env = new_ros_env()
    graph = MissionGraph(ros_executable, env, repo_root / CONFIG, one_recorder_each(base), SEED,
                         sim_params=(f'peer_grace_period:={PEER_GRACE_S}',))
    recorders = {name: graph.recorders[f'recorder_{name}'] for name in RECORDERS}
    waypoints = graph.nodes['waypoint_manager_node']
    try:
        if not waypoints.wait_for_line('w1 detected', DETECTION_TIMEOUT_S):
            pytest.fail(f'w1 was never detected\n{graph.logs()}')
        recorders['sigint'].proc.send_signal(signal.SIGINT)
        if not waypoints.wait_for_line('w3 detected', DETECTION_TIMEOUT_S):
            pytest.fail(f'w3 was never detected\n{graph.logs()}')
        graph.pause()
        recorders['sigint'].wait(DRAIN_TIMEOUT_S)
        recorders['sigterm'].interrupt(DRAIN_TIMEOUT_S, signal.SIGTERM)
        idle = recorders['sigkill'].wait_until_idle(DRAIN_QUIET_S, IDLE_TIMEOUT_S)
        recorders['sigkill'].kill()
        graph.resume()
        sim_status = graph.sim.wait(FLIGHT_END_TIMEOUT_S)
    finally:
        graph.stop()
    return {'bags': {name: base / name for name in RECORDERS}, 'recorders': recorders,
            'sim_status': sim_status, 'idle': idle, 'env': env, 'logs': graph.logs()}


def topic_messages(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    """(log time, data) per topic, in the order read (each topic's recording order)."""
    rows = defaultdict(list)
    for message in open_bag(bag).messages():
        rows[message.topic].append((message.log_time_ns, message.data))
    return dict(rows)


def comparable(topic: str, rows: list[tuple[int, bytes]]) -> list:
    """
    Return what two recorders must agree on: (log time, data).

    Or only the data of a type with no leading stamp (MarkerArray), which a recorder logs at the
    latest /clock it has seen when it gets it. Seen in fresh-clone runs: the latched markers of t =
    0 logged at 0.4 s by one recorder and at 0 by another; a detection's (stamped 12.1 s inside) at
    12.0 s by one.
    """
    if bag_format.has_leading_stamp(topics.TOPIC_TYPES[topic]):
        return rows
    return [data for _, data in rows]


def test_the_mission_flew_through_the_faults(mission):
    assert mission['sim_status'] == 0, mission['logs']           # mission complete
    status = {name: r.proc.returncode for name, r in mission['recorders'].items()}
    assert status == {'reference': 0, 'sigterm': 0, 'sigkill': -signal.SIGKILL, 'sigint': 0}
    assert mission['idle'], mission['logs']
    for recorder in mission['recorders'].values():
        assert 'Traceback' not in recorder.log, logs(recorder)


@pytest.mark.parametrize('name', ['sigterm', 'sigint'])
def test_a_recorder_stopped_mid_mission_finishes_its_bag(mission, name):
    bag = mission['bags'][name]
    mcap = bag / f'{name}_0.mcap'
    assert mcap.read_bytes().endswith(MCAP_MAGIC)     # closed by its footer
    with mcap.open('rb') as stream:
        reader = make_reader(stream, validate_crcs=True)
        summary = reader.get_summary()
        counted = Counter(channel.topic for _, channel, _ in reader.iter_messages())
    assert summary is not None and len(summary.chunk_indexes) > 1
    indexed = {summary.channels[channel].topic: n
               for channel, n in summary.statistics.channel_message_counts.items()}
    info = bag_format.read_metadata(bag)
    listed = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert listed == indexed == dict(counted) and set(counted) == set(topics.TOPIC_TYPES)
    assert info['message_count'] == sum(counted.values())
    with Reader(bag) as rosbag:
        assert rosbag.message_count == sum(counted.values())
        assert Counter(c.topic for c, _, _ in rosbag.messages()) == counted
    opened = open_bag(bag)
    assert len(list(opened.messages())) == sum(counted.values()) and not opened.problems
    # The start of the flight, nothing skipped: each topic's first messages of the reference.
    reference = topic_messages(mission['bags']['reference'])
    recorded = topic_messages(bag)
    for topic, rows in recorded.items():
        assert comparable(topic, rows) == comparable(topic, reference[topic][:len(rows)]), topic
    assert 0 < len(recorded[topics.POSE]) < len(reference[topics.POSE])


def test_sigterm_drains_everything_sent_before_it(mission):
    """Stopped while the graph stood still: every message stamped before its last state."""
    reference = topic_messages(mission['bags']['reference'])
    recorded = topic_messages(mission['bags']['sigterm'])
    last_state = recorded[topics.ODOMETRY][-1][0]   # every state
    for topic, rows in reference.items():
        sent = [row for row in rows if row[0] < last_state]
        assert comparable(topic, recorded[topic][:len(sent)]) == comparable(topic, sent), topic
    assert last_state >= 18_100_000_000                # w3 was detected at 18.10 s


def test_a_killed_recorder_loses_at_most_the_open_chunk(mission, capsys):
    """
    Everything the killed recorder had received is what the sigterm recorder drained.

    It lost at most one chunk_size of message records, the rest is readable, in order.
    """
    bag = mission['bags']['sigkill']
    info = bag_format.read_metadata(bag)
    assert {t['topic_metadata']['name'] for t in info['topics_with_message_count']} == \
        set(topics.TOPIC_TYPES)
    opened = open_bag(bag)
    assert len(list(opened.messages())) > 0
    (problem,) = opened.problems
    assert 'no summary' in problem and 'lost' in problem
    received = topic_messages(mission['bags']['sigterm'])
    kept = topic_messages(bag)
    lost_records = lost_bytes = 0
    for topic, rows in received.items():
        got = kept.get(topic, [])
        assert comparable(topic, got) == comparable(topic, rows[:len(got)]), topic
        lost_records += len(rows) - len(got)
        lost_bytes += sum(MESSAGE_RECORD_OVERHEAD + len(data) for _, data in rows[len(got):])
    # The bound in sim time: the graph records at a steady rate (the same messages every
    # tick), so chunk_size bytes are chunk_size / rate seconds, give or take one tick.
    reference = topic_messages(mission['bags']['reference'])
    span_ns = reference[topics.ODOMETRY][-1][0] - reference[topics.ODOMETRY][0][0]
    rate = sum(MESSAGE_RECORD_OVERHEAD + len(d) for rows in reference.values()
               for _, d in rows) / (span_ns / 1e9)
    lost_s = (received[topics.ODOMETRY][-1][0] - kept[topics.ODOMETRY][-1][0]) / 1e9
    with capsys.disabled():
        print(f'\nSIGKILL at {received[topics.ODOMETRY][-1][0] / 1e9:.2f} s of sim time lost '
              f'{lost_records} messages, {lost_bytes} B of records ({lost_s:.2f} s of sim '
              f'time); bound {DEFAULT_CHUNK_SIZE} B = {DEFAULT_CHUNK_SIZE / rate:.2f} s at '
              f'{rate / 1e3:.1f} kB per sim second')
    assert lost_bytes <= DEFAULT_CHUNK_SIZE, problem
    assert lost_s <= DEFAULT_CHUNK_SIZE / rate + TICK_NS / 1e9, problem


def test_analyze_uses_the_killed_bag_and_says_what_was_lost(mission, repo_root, ros_executable,
                                                            tmp_path):
    bag = mission['bags']['sigkill']
    kept = topic_messages(bag)
    result = subprocess.run([str(ros_executable('mission_analysis', 'analyze')), str(bag),
                             '--out', str(tmp_path), '--config', str(repo_root / CONFIG)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert 'Traceback' not in result.stdout + result.stderr
    lines = result.stderr.splitlines()
    assert lines and all(line.startswith('analyze: warning: ') for line in lines), lines
    (lost,) = [line for line in lines if 'lost' in line]
    # The latest log time of what analyze reads (not of every topic: a wrench can reach the
    # recorder before the state it answers, and analyze does not read the wrenches).
    last = max(t for topic, rows in kept.items() if topic in WANTED for t, _ in rows)
    assert f'up to log time {last / 1e9:.9f} s; what was recorded after that is lost' in lost
    metrics = json.loads((tmp_path / 'metrics.json').read_text())
    assert not metrics['completed']
    assert metrics['duration_s'] == pytest.approx(kept[topics.POSE][-1][0] / 1e9, abs=0.1)
    for figure in FIGURES:
        assert (tmp_path / figure).is_file(), figure


def test_replay_plays_the_killed_bag_and_says_what_was_lost(mission, ros_executable):
    bag = mission['bags']['sigkill']
    readable = sum(len(rows) for rows in topic_messages(bag).values())
    process = replay(ros_executable, mission['env'], bag, '--rate', '100')
    assert process.proc.returncode == 0, logs(process)
    assert 'Traceback' not in process.log
    assert f'published {readable} messages' in process.log, logs(process)
    warnings = [line for line in process.lines if line.startswith('bag_replay: warning:')]
    assert len(warnings) == 1 and 'lost' in warnings[0], logs(process)


# --------------------------------------------------------------------------- random files

def run_cli(args: list[object], env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, env=env,
                          timeout=120)


@settings(max_examples=5, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=4096), magic=st.booleans())
def test_random_files_through_analyze_and_replay_are_one_line(repo_root, ros_executable,
                                                              ros_env, tmp_path_factory,
                                                              data, magic):
    folder = tmp_path_factory.mktemp('random')
    path = folder / 'random.mcap'
    path.write_bytes(MCAP_MAGIC + data if magic else data)
    for prog, args in (('analyze', [ros_executable('mission_analysis', 'analyze'), path,
                                    '--config', repo_root / CONFIG, '--out', folder / 'out']),
                       ('bag_replay', [ros_executable('mcap_bag', 'bag_replay'), path])):
        result = run_cli(args, ros_env)
        lines = result.stderr.splitlines()
        assert result.returncode != 0, (prog, result.stdout)
        assert 'Traceback' not in result.stderr + result.stdout, (prog, result.stderr)
        assert len(lines) == 1 and lines[0].startswith(f'{prog}: '), (prog, lines)
