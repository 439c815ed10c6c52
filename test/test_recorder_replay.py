"""
System tests of ``mcap_recorder`` and ``bag_replay``: real processes, real DDS.

A helper (``support/publish_contract.py``) publishes known messages on every contract topic;
the installed ``mcap_recorder`` records them and is stopped with SIGINT; the bag is read back
with the ``mcap`` reader, ``mcap-ros2-support``'s decoder and ``rosbags``. Then ``bag_replay``
plays it to a subscriber in this process, which must receive the same bytes in order.
"""

from __future__ import annotations

from collections import defaultdict
import os
from pathlib import Path
import shutil
import sys
import time

from mcap.reader import make_reader
from mcap_bag import bag_format
from mcap_bag.bag_reader import open_bag
from mcap_ros2.decoder import DecoderFactory
import pytest
from quad_common import topics
from quad_common.cdr import stamp_ns_from_cdr
from quad_common.ros_qos import STREAM_QOS
import rclpy
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
from support.contract_messages import make_message, stamp_ns
from support.mission_graph import replay, start_recorder
from support.processes import LoggedProcess, logs
from support.topic_driver import TopicDriver
from support.waiting import wait_until
import yaml

COUNT = 40               # messages per topic
CHUNK_SIZE = 4096        # small chunks, so the bag has several (and can be cut between them)
FILE_LIMIT = 16384       # bytes: the largest bag file the failing-write test allows
MATCH_TIMEOUT_S = 20.0   # s: the recorder's subscription matching a publisher of this process
PUBLISHER = Path(__file__).resolve().parent / 'support' / 'publish_contract.py'
UNSTAMPED = {topic for topic, name in topics.TOPIC_TYPES.items()
             if not bag_format.has_leading_stamp(name)}
"""Contract topics whose type has no header (the markers): log time is the latest /clock."""


def expected_messages(count: int = COUNT) -> dict[str, list[tuple[int, object]]]:
    """(stamp, message) of every message the helper publishes, per topic, in order."""
    return {topic: [(stamp_ns(i), make_message(topic, i, stamp_ns(i))) for i in range(count)]
            for topic in topics.TOPIC_TYPES}


def publish(env, *args: str, timeout: float = 30) -> LoggedProcess:
    """Run the helper publisher to its end (killed after ``timeout`` s)."""
    publisher = LoggedProcess('publish_contract', [sys.executable, PUBLISHER, *args], env)
    status = publisher.wait(timeout)
    if status != 0:
        publisher.kill()
    return publisher


def record(ros_executable, env, bag_dir: Path, count: int, rate: float,
           *params: str) -> tuple[LoggedProcess, LoggedProcess, float]:
    """
    Record ``count`` messages per topic; returns the recorder.

    The publisher and the CPU seconds the recorder used from its start of recording to the
    publisher's end.
    """
    recorder = start_recorder(ros_executable, env, bag_dir, *params)
    cpu_start = recorder.cpu_seconds()
    publisher = publish(env, '--count', str(count), '--rate', str(rate))
    cpu = recorder.cpu_seconds() - cpu_start if recorder.proc.poll() is None else float('nan')
    status = recorder.interrupt(timeout=20)
    if publisher.proc.returncode != 0 or status != 0:
        recorder.kill()
        pytest.fail(f'recording failed (publisher {publisher.proc.returncode}, recorder '
                    f'{status})\n{logs(publisher, recorder)}')
    return recorder, publisher, cpu


@pytest.fixture(scope='module')
def recording(ros_executable, new_ros_env, tmp_path_factory):
    bag_dir = tmp_path_factory.mktemp('rec') / 'flight'
    recorder, publisher, _ = record(ros_executable, new_ros_env(), bag_dir, COUNT, 200.0,
                                    f'chunk_size:={CHUNK_SIZE}')
    return {'bag': bag_dir, 'recorder': recorder, 'publisher': publisher,
            'logs': logs(publisher, recorder)}


def read_mcap(path: Path) -> dict[str, list[tuple[int, int, bytes]]]:
    """(log time, publish time, data) per topic, in log-time order."""
    by_topic = defaultdict(list)
    with path.open('rb') as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            by_topic[channel.topic].append((message.log_time, message.publish_time,
                                            bytes(message.data)))
    return dict(by_topic)


# --------------------------------------------------------------------------- recorder

def test_recorder_logs_the_bag_and_the_counts(recording):
    log = recording['recorder'].log
    assert f"recording {len(topics.TOPIC_TYPES)} topics to {recording['bag']}" in log, log
    for topic in topics.TOPIC_TYPES:
        assert f'{topic}: {COUNT} messages' in log, recording['logs']
    assert 'Traceback' not in log


def test_bag_directory_has_metadata_and_mcap(recording):
    bag = recording['bag']
    assert sorted(p.name for p in bag.iterdir()) == ['flight_0.mcap', 'metadata.yaml']
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['ros_distro'] == 'jazzy'
    assert info['relative_file_paths'] == ['flight_0.mcap']
    total = COUNT * len(topics.TOPIC_TYPES)
    assert info['message_count'] == total == info['files'][0]['message_count']
    assert info['starting_time']['nanoseconds_since_epoch'] == stamp_ns(0)
    assert info['duration']['nanoseconds'] == stamp_ns(COUNT - 1) - stamp_ns(0)
    listed = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert set(listed) == set(topics.TOPIC_TYPES)
    for name, entry in listed.items():
        meta = entry['topic_metadata']
        assert entry['message_count'] == COUNT
        assert meta['type'] == topics.TOPIC_TYPES[name]
        assert meta['serialization_format'] == 'cdr'
        assert meta['type_description_hash'].startswith('RIHS01_')
        (offered,) = meta['offered_qos_profiles']      # the helper's one publisher
        assert offered['reliability'] == 'reliable'
        assert offered['durability'] == 'transient_local'


def test_every_published_message_is_in_the_bag_stamped(recording):
    recorded = read_mcap(recording['bag'] / 'flight_0.mcap')
    assert set(recorded) == set(topics.TOPIC_TYPES)
    for topic, expected in expected_messages().items():
        got = recorded[topic]
        assert all(log == pub for log, pub, _ in got), topic   # publish time = log time
        # Messages, not bytes: CDR alignment padding is not zeroed by the serializer.
        cls = bag_format.message_class(topics.TOPIC_TYPES[topic])
        assert [deserialize_message(data, cls) for _, _, data in got] == \
            [msg for _, msg in expected], topic
        if topic in UNSTAMPED:   # message i comes a round (all topics) after /clock i - 1
            assert all(stamp_ns(i - 1) <= log <= stamp_ns(i)
                       for i, (log, _, _) in enumerate(got) if i), topic
            continue
        assert [log for log, _, _ in got] == [stamp for stamp, _ in expected], topic
        assert [stamp_ns_from_cdr(data) for _, _, data in got] == \
            [stamp for stamp, _ in expected]


def test_mcap_layout_is_the_ros2_profile(recording):
    with (recording['bag'] / 'flight_0.mcap').open('rb') as stream:
        reader = make_reader(stream)
        header, summary = reader.get_header(), reader.get_summary()
        metadata = list(reader.iter_metadata())
    assert header.profile == 'ros2' and 'mcap_recorder' in header.library
    assert len(summary.chunk_indexes) > 1
    assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
    assert len(summary.schemas) == len(set(topics.TOPIC_TYPES.values()))
    for schema in summary.schemas.values():
        assert schema.encoding == 'ros2msg'
        assert schema.data.decode() == bag_format.message_definition(schema.name)
    for channel in summary.channels.values():
        assert channel.message_encoding == 'cdr'
        assert bag_format.parse_qos_profiles(channel.metadata['offered_qos_profiles'])
    (record,) = metadata
    assert record.name == 'rosbag2'
    inner = yaml.safe_load(record.metadata['serialized_metadata'])
    assert inner['version'] == 9 and inner['message_count'] == COUNT * len(topics.TOPIC_TYPES)


def test_rosbags_reads_and_deserializes_every_message(recording):
    typestore = get_typestore(Stores.ROS2_JAZZY)
    counts = defaultdict(int)
    with Reader(recording['bag']) as reader:
        assert reader.message_count == COUNT * len(topics.TOPIC_TYPES)
        for connection, timestamp, raw in reader.messages():
            msg = typestore.deserialize_cdr(raw, connection.msgtype)
            if connection.topic in UNSTAMPED:
                stamp = msg.markers[0].header.stamp   # stamped at publishing, logged after
                assert timestamp <= stamp.sec * 10**9 + stamp.nanosec
            else:
                stamp = msg.clock if connection.topic == topics.CLOCK else msg.header.stamp
                assert timestamp == stamp.sec * 10**9 + stamp.nanosec
            counts[connection.topic] += 1
    assert counts == {topic: COUNT for topic in topics.TOPIC_TYPES}
    # AnyReader builds its types from the definitions stored in the bag.
    with AnyReader([recording['bag']]) as reader:
        decoded = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    assert len(decoded) == COUNT * len(topics.TOPIC_TYPES)


def test_mcap_ros2_decodes_every_message(recording):
    counts = defaultdict(int)
    with (recording['bag'] / 'flight_0.mcap').open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            if channel.topic == topics.POSE:
                index = counts[channel.topic]
                assert decoded.pose.position.x == pytest.approx(0.001 * index)
                assert decoded.header.frame_id == topics.WORLD_FRAME
            if channel.topic == topics.MISSION_STATUS:
                assert decoded.status[0].message == f'tick {counts[channel.topic]}'
            counts[channel.topic] += 1
    assert counts == {topic: COUNT for topic in topics.TOPIC_TYPES}


def unusable_bag_dir(case: str, tmp_path: Path) -> Path:
    """
    Return a bag_dir the recorder must refuse.

    Root writes into a 0555 folder, so for root the read-only case is under /sys, where not even
    root creates a directory.
    """
    if case == 'exists':
        return tmp_path
    if case == 'under-a-file':
        (tmp_path / 'file').write_text('')
        return tmp_path / 'file' / 'bag'
    if case == 'read-only':
        if os.geteuid() == 0:
            return Path('/sys/quad_sim_test_bag')
        (tmp_path / 'ro').mkdir()
        (tmp_path / 'ro').chmod(0o555)
        return tmp_path / 'ro' / 'bag'
    return Path('/proc/quad_sim_test/bag')              # 'proc': no such directory


@pytest.mark.parametrize('case, reason', [
    ('exists', 'exists already'),
    ('under-a-file', 'cannot create the bag (Not a directory)'),
    ('read-only', 'cannot create the bag ('),
    ('proc', 'cannot create the bag (No such file or directory)'),
], ids=['exists', 'under-a-file', 'read-only', 'proc'])
def test_recorder_refuses_a_bag_dir_it_cannot_use(ros_executable, ros_env, tmp_path, case,
                                                  reason):
    bag_dir = unusable_bag_dir(case, tmp_path)
    args = [ros_executable('mcap_bag', 'mcap_recorder'), '--ros-args', '-p',
            f'bag_dir:={bag_dir}']
    recorder = LoggedProcess('mcap_recorder', args, ros_env)
    status = recorder.wait(20)
    lines = [line for line in recorder.lines if line.strip()]
    assert status == 2, logs(recorder)
    assert len(lines) == 1, lines
    assert lines[0].startswith(f'mcap_recorder: error: bag_dir: {bag_dir}'), lines
    assert reason in lines[0], lines


def test_a_failing_write_stops_the_recorder_with_one_line(ros_executable, ros_env, tmp_path):
    """
    Check that a write failure stops the recorder with one error line, the bag kept.

    The bag file may not grow past FILE_LIMIT bytes (RLIMIT_FSIZE: writes beyond fail as on a
    full disk): one error line naming the file, exit 1, and the file holds its complete
    chunks, read as a cut bag.
    """
    assert shutil.which('prlimit'), 'needs prlimit (util-linux, on every Debian and Ubuntu)'
    bag_dir = tmp_path / 'full'
    recorder = start_recorder(ros_executable, ros_env, bag_dir, f'chunk_size:={CHUNK_SIZE}',
                              wrapper=('prlimit', f'--fsize={FILE_LIMIT}', '--'))
    publish(ros_env, '--count', str(5 * COUNT), '--rate', '200')
    status = recorder.wait(20)
    if status is None:
        recorder.kill()
    own = [line for line in recorder.lines if '[mcap_recorder]' in line]
    errors = [line for line in own if '[ERROR]' in line]
    assert status == 1, logs(recorder)
    assert len(errors) == 1, logs(recorder)
    assert f"cannot write the bag {bag_dir / 'full_0.mcap'} (File too large): stopping" in \
        errors[0]
    assert 'Traceback' not in recorder.log
    mcap = bag_dir / 'full_0.mcap'
    assert mcap.stat().st_size <= FILE_LIMIT
    bag = open_bag(bag_dir)
    assert list(bag.messages()) and len(bag.problems) == 1, bag.problems


def test_killed_recorder_leaves_a_recognisable_readable_bag(ros_executable, ros_env, tmp_path):
    """
    SIGKILL (no drain, no summary): metadata.yaml lists every topic, and the completed chunks.

    All but at most the last chunk_size bytes of messages, are readable.
    """
    bag_dir = tmp_path / 'killed'
    recorder = start_recorder(ros_executable, ros_env, bag_dir, f'chunk_size:={CHUNK_SIZE}')
    publisher = publish(ros_env, '--count', str(COUNT), '--rate', '200')
    recorder.kill()
    assert publisher.proc.returncode == 0, logs(publisher, recorder)
    info = bag_format.read_metadata(bag_dir)
    assert {t['topic_metadata']['name'] for t in info['topics_with_message_count']} == \
        set(topics.TOPIC_TYPES)
    bag = open_bag(bag_dir)
    assert set(bag.topics) == set(topics.TOPIC_TYPES)
    read = list(bag.messages())
    (problem,) = bag.problems
    assert 'no summary' in problem
    total = COUNT * len(topics.TOPIC_TYPES)
    lost_bytes = (total - len(read)) * 110         # ~110 B per message record in this mix
    assert 0 < len(read) <= total and lost_bytes <= 2 * CHUNK_SIZE, problem
    expected = expected_messages()
    for topic in topics.TOPIC_TYPES:      # what was read is the start of what was published
        stamps = [m.log_time_ns for m in read if m.topic == topic]
        assert stamps == [stamp for stamp, _ in expected[topic][:len(stamps)]], topic


def test_recorder_keeps_up_with_the_graph(ros_executable, ros_env, tmp_path):
    """3000 messages at 1200 messages/s (12 topics x 100 Hz): none lost, little CPU."""
    count = 250
    recorder, publisher, cpu = record(ros_executable, ros_env, tmp_path / 'fast', count, 100.0)
    counts = {t: len(rows) for t, rows in read_mcap(tmp_path / 'fast' / 'fast_0.mcap').items()}
    assert counts == {topic: count for topic in topics.TOPIC_TYPES}, logs(publisher, recorder)
    total = count * len(topics.TOPIC_TYPES)
    print(f'recorder: {total} messages, {cpu:.2f} s CPU while recording '
          f'({1e6 * cpu / total:.0f} us per message, discovery included)')
    assert cpu / total < 1e-3, logs(recorder)


def test_recorder_records_a_topic_outside_the_contract(ros_executable, ros_env, tmp_path,
                                                       monkeypatch):
    """
    Check that a topic not in the contract is subscribed once the graph shows its type.

    Without a leading stamp its log time is the node's clock (wall time here: use_sim_time false).
    """
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', ros_env['ROS_AUTOMATIC_DISCOVERY_RANGE'])
    recorder = start_recorder(ros_executable, ros_env, tmp_path / 'extra',
                              'topics:=[/chatter, /quad/pose]', 'use_sim_time:=false')
    context = Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        node = rclpy.create_node('chatter', context=context)
        publisher = node.create_publisher(bag_format.message_class('std_msgs/msg/String'),
                                          '/chatter', STREAM_QOS)
        before = time.time_ns()
        for i in range(5):
            publisher.publish(bag_format.message_class('std_msgs/msg/String')(data=f'hi {i}'))
        assert recorder.wait_for_line('/chatter: found type std_msgs/msg/String', 20), \
            logs(recorder)
        assert wait_until(publisher.get_subscription_count, lambda n: n >= 1, MATCH_TIMEOUT_S)
        assert publisher.wait_for_all_acked(Duration(seconds=20))
    finally:
        rclpy.try_shutdown(context=context)
    assert recorder.interrupt(timeout=20) == 0, logs(recorder)
    after = time.time_ns()
    recorded = read_mcap(tmp_path / 'extra' / 'extra_0.mcap')
    assert list(recorded) == ['/chatter'], logs(recorder)
    assert len(recorded['/chatter']) == 5
    assert all(before <= log <= after for log, _, _ in recorded['/chatter'])
    assert 'no messages on /quad/pose' in recorder.log


def test_recorder_gets_what_a_publisher_sent_before_the_recorder_matched_it(
        ros_executable, ros_env, tmp_path, monkeypatch):
    """
    Check that a node restarted in flight answers at once.

    The recorder may match its publishers a second later. Poses sent by a transient-local publisher
    (ours) before any match come from its history; a volatile publisher (rclpy's default, an
    external plant) is recorded too, from the match on.
    """
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', ros_env['ROS_AUTOMATIC_DISCOVERY_RANGE'])
    recorder = start_recorder(ros_executable, ros_env, tmp_path / 'late',
                              f'topics:=[{topics.POSE}, {topics.ACTIVE_WAYPOINT}]')
    context = Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    count = 30   # < STREAM_HISTORY (100): all of them are in the publisher's history
    try:
        node = rclpy.create_node('restarted_publisher', context=context)
        pose = node.create_publisher(bag_format.message_class(topics.TOPIC_TYPES[topics.POSE]),
                                     topics.POSE, STREAM_QOS)
        for i in range(count):   # at once: nothing is matched yet
            pose.publish(make_message(topics.POSE, i, stamp_ns(i)))
        active = node.create_publisher(
            bag_format.message_class(topics.TOPIC_TYPES[topics.ACTIVE_WAYPOINT]),
            topics.ACTIVE_WAYPOINT, 10)
        assert wait_until(lambda: min(pose.get_subscription_count(),
                                      active.get_subscription_count()),
                          lambda n: n >= 1, MATCH_TIMEOUT_S), logs(recorder)
        active.publish(make_message(topics.ACTIVE_WAYPOINT, 0, stamp_ns(0)))
        assert pose.wait_for_all_acked(Duration(seconds=20))
        assert active.wait_for_all_acked(Duration(seconds=20))
    finally:
        rclpy.try_shutdown(context=context)
    assert recorder.interrupt(timeout=20) == 0, logs(recorder)
    recorded = read_mcap(tmp_path / 'late' / 'late_0.mcap')
    assert [log for log, _, _ in recorded.get(topics.POSE, [])] == [
        stamp_ns(i) for i in range(count)], logs(recorder)
    assert [log for log, _, _ in recorded.get(topics.ACTIVE_WAYPOINT, [])] == [stamp_ns(0)]


def test_unstamped_message_gets_the_latest_recorded_clock_or_the_first_one(
        ros_executable, ros_env, tmp_path, monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', ros_env['ROS_AUTOMATIC_DISCOVERY_RANGE'])
    recorder = start_recorder(ros_executable, ros_env, tmp_path / 'sim',
                              'topics:=[/clock, /chatter]')        # use_sim_time: default true
    context = Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    string = bag_format.message_class('std_msgs/msg/String')
    try:
        node = rclpy.create_node('clock_and_chatter', context=context)
        clock = node.create_publisher(bag_format.message_class('rosgraph_msgs/msg/Clock'),
                                      topics.CLOCK, STREAM_QOS)
        chatter = node.create_publisher(string, '/chatter', STREAM_QOS)
        assert recorder.wait_for_line('/chatter: found type', 20), logs(recorder)
        assert wait_until(lambda: min(clock.get_subscription_count(),
                                      chatter.get_subscription_count()),
                          lambda n: n >= 1, MATCH_TIMEOUT_S), logs(recorder)
        # Before any /clock: held, and written at the first one (not at the node's clock).
        chatter.publish(string(data='before the clock'))
        assert chatter.wait_for_all_acked(Duration(seconds=20))
        # /clock is a stream: the recorder's volatile subscription hears it once matched.
        clock.publish(make_message(topics.CLOCK, 0, 7_000_000_123))
        # Acknowledged: in the recorder's queue before the chatter message, so taken first.
        assert clock.wait_for_all_acked(Duration(seconds=20))
        chatter.publish(string(data='at 7 s'))
        assert chatter.wait_for_all_acked(Duration(seconds=20))
    finally:
        rclpy.try_shutdown(context=context)
    assert recorder.interrupt(timeout=20) == 0, logs(recorder)
    recorded = read_mcap(tmp_path / 'sim' / 'sim_0.mcap')
    got = [(log, deserialize_message(data, string).data) for log, _, data in recorded['/chatter']]
    assert got == [(7_000_000_123, 'before the clock'), (7_000_000_123, 'at 7 s')], logs(recorder)


# --------------------------------------------------------------------------- replay

@pytest.fixture
def collector_factory(ros_env):
    """``make({topic: type name})``: a TopicDriver collecting those topics' raw bytes."""
    made = []

    def make(topic_types: dict[str, str]) -> TopicDriver:
        collects = {topic: bag_format.message_class(name) for topic, name in topic_types.items()}
        made.append(TopicDriver(ros_env, {}, collects, name='replay_collector', raw=True))
        return made[-1]
    yield make
    for collector in made:
        collector.close()


def test_replay_delivers_the_recorded_bytes_in_order(recording, ros_executable, ros_env,
                                                     collector_factory):
    recorded = read_mcap(recording['bag'] / 'flight_0.mcap')
    collector = collector_factory(dict(topics.TOPIC_TYPES))
    started = time.monotonic()
    process = replay(ros_executable, ros_env, recording['bag'], '--rate', '2',
                     '--wait-for-subscribers', '1')
    assert process.proc.returncode == 0, logs(process)
    wall = time.monotonic() - started
    assert collector.wait_for_counts({t: COUNT for t in topics.TOPIC_TYPES}, timeout=10), \
        logs(process) + '\nreceived ' + str({t: len(v) for t, v in collector.received.items()})
    for topic in topics.TOPIC_TYPES:
        assert collector.received[topic] == [data for _, _, data in recorded[topic]], topic
        assert f'  {topic}: {COUNT}' in process.log
    assert 'synthesized' not in process.log     # the bag's own /clock was replayed
    # The timing is the bag's at rate 2: (COUNT - 1) * 10 ms / 2 of messages at least.
    assert wall >= (stamp_ns(COUNT - 1) - stamp_ns(0)) / 2e9


def test_replay_synthesizes_clock_from_log_times(recording, ros_executable, ros_env,
                                                 collector_factory):
    chosen = [topics.POSE, topics.WRENCH_COMMAND]
    collector = collector_factory({t: topics.TOPIC_TYPES[t] for t in chosen + [topics.CLOCK]})
    process = replay(ros_executable, ros_env, recording['bag'] / 'flight_0.mcap',
                     '--topics', *chosen, '--rate', '4', '--wait-for-subscribers', '1',
                     '--start-delay', '0.2')
    assert process.proc.returncode == 0, logs(process)
    assert collector.wait_for_counts({topics.POSE: COUNT, topics.WRENCH_COMMAND: COUNT,
                                      topics.CLOCK: COUNT}, timeout=10), logs(process)
    clock = [stamp_ns_from_cdr(d) for d in collector.received[topics.CLOCK]]
    assert clock == [stamp_ns(i) for i in range(COUNT)]     # one per distinct log time
    assert f'{topics.CLOCK} (synthesized from log times): {COUNT}' in process.log


BAD_INPUT = [
    (['{tmp}/missing'], 'bag_replay: error: BAG: {tmp}/missing: no such file or directory'),
    (['{tmp}'], 'bag_replay: error: BAG: {tmp}: not a bag'),
    (['{bag}', '--topics', '/nope'], 'bag_replay: error: --topics: /nope is not in the bag'),
    (['{bag}', '--rate', '0'], 'bag_replay: error: --rate: expected a finite number > 0'),
    (['{bag}', '--rate', '-1'], 'bag_replay: error: --rate: expected a finite number > 0'),
]


@pytest.mark.parametrize('args, message', BAD_INPUT,
                         ids=['missing', 'not-a-bag', 'unknown-topic', 'rate-0', 'rate-neg'])
def test_replay_refuses_bad_input_in_one_line(recording, ros_executable, ros_env, tmp_path,
                                              args, message):
    fill = {'tmp': tmp_path, 'bag': recording['bag']}
    process = replay(ros_executable, ros_env, *[a.format(**fill) for a in args])
    lines = [line for line in process.lines if line.strip()]
    assert process.proc.returncode == 2, logs(process)
    assert len(lines) == 1 and lines[0].startswith(message.format(**fill)), lines


def test_replay_of_a_truncated_bag_reads_what_is_there(recording, ros_executable, ros_env,
                                                       tmp_path):
    cut = tmp_path / 'cut'
    shutil.copytree(recording['bag'], cut)
    mcap = cut / 'flight_0.mcap'
    size = mcap.stat().st_size
    with mcap.open('r+b') as stream:
        stream.truncate(size // 2)
    process = replay(ros_executable, ros_env, cut, '--rate', '100')
    assert process.proc.returncode == 0, logs(process)
    published = int(process.log.split('published ', 1)[1].split()[0])
    assert 0 < published < COUNT * len(topics.TOPIC_TYPES), logs(process)
    warnings = [line for line in process.lines if line.startswith('bag_replay: warning:')]
    assert len(warnings) == 1 and 'truncated' in warnings[0], logs(process)
    assert 'Traceback' not in process.log
    with mcap.open('r+b') as stream:   # nothing but the header left: nothing readable
        stream.truncate(40)
    process = replay(ros_executable, ros_env, cut)
    assert process.proc.returncode == 1, logs(process)
    assert 'published 0 messages' in process.log and 'Traceback' not in process.log
