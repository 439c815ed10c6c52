"""
Unit tests of mcap_bag.bag_writer and mcap_bag.bag_reader, without DDS.

Bags written by BagWriter must be read by rosbags (the rosbag2 reader of the Python world)
and by our reader; a writer that never closed (a crash) leaves a bag whose completed chunks
are still readable.
"""

from __future__ import annotations

from mcap_bag import bag_format as fmt
from mcap_bag import bag_summary
from mcap_bag.bag_reader import open_bag
from mcap_bag.bag_writer import BagWriteError, BagWriter
import numpy as np
import pytest
from quad_common import topics
from quad_common.cdr import stamp_ns_from_cdr
from rclpy.serialization import serialize_message
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores

QOS = fmt.qos_profile_dict(3, 0, 1, 1, 2**63 - 1, 2**63 - 1, 1, 2**63 - 1, False)
STEP_NS = 10_000_000


def pose_bytes(index: int) -> bytes:
    msg = fmt.message_class('geometry_msgs/msg/PoseStamped')()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(100 * 10**9 + index * STEP_NS,
                                                            10**9)
    msg.pose.position.x = float(index)
    return serialize_message(msg)


def clock_bytes(index: int) -> bytes:
    msg = fmt.message_class('rosgraph_msgs/msg/Clock')()
    msg.clock.sec, msg.clock.nanosec = divmod(100 * 10**9 + index * STEP_NS, 10**9)
    return serialize_message(msg)


def write_bag(bag_dir, count: int, chunk_size: int = 2048,
              close: bool = True) -> tuple[BagWriter, dict[str, list[bytes]]]:
    """Return a bag of ``count`` clock and pose messages; the writer and the bytes written."""
    writer = BagWriter(bag_dir, chunk_size=chunk_size)
    writer.create()
    writer.add_topic(topics.CLOCK, 'rosgraph_msgs/msg/Clock', [QOS])
    writer.add_topic(topics.POSE, 'geometry_msgs/msg/PoseStamped', [QOS, QOS])
    written = {topics.CLOCK: [], topics.POSE: []}
    for i in range(count):
        for topic, data in ((topics.CLOCK, clock_bytes(i)), (topics.POSE, pose_bytes(i))):
            writer.write(topic, data, stamp_ns_from_cdr(data))
            written[topic].append(data)
    if close:
        writer.close()
    return writer, written


def test_written_bag_is_read_by_rosbags(tmp_path):
    bag = tmp_path / 'run1'
    write_bag(bag, 200)
    assert sorted(p.name for p in bag.iterdir()) == ['metadata.yaml', 'run1_0.mcap']
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        assert reader.message_count == 400
        assert reader.start_time == 100 * 10**9
        assert reader.duration == 199 * STEP_NS + 1        # rosbags counts end inclusive
        pose = next(c for c in reader.connections if c.topic == topics.POSE)
        assert pose.msgcount == 200 and pose.msgtype == 'geometry_msgs/msg/PoseStamped'
        (qos, _) = pose.ext.offered_qos_profiles
        assert qos.reliability == QosReliability.RELIABLE
        assert qos.durability == QosDurability.TRANSIENT_LOCAL
        xs = [typestore.deserialize_cdr(raw, c.msgtype).pose.position.x
              for c, _, raw in reader.messages([pose])]
    assert xs == [float(i) for i in range(200)]


def test_written_bag_is_read_back_in_log_time_order(tmp_path):
    _, written = write_bag(tmp_path / 'run', 100)
    bag = open_bag(tmp_path / 'run')
    assert bag.topics == {topics.CLOCK: 'rosgraph_msgs/msg/Clock',
                          topics.POSE: 'geometry_msgs/msg/PoseStamped'}
    assert bag.expected_counts == {topics.CLOCK: 100, topics.POSE: 100}
    messages = list(bag.messages())
    assert not bag.problems
    times = [m.log_time_ns for m in messages]
    assert times == sorted(times) and len(messages) == 200
    poses = [m.data for m in messages if m.topic == topics.POSE]
    assert poses == written[topics.POSE]
    # A single .mcap file is a bag too; a topic subset reads only that topic.
    only = list(open_bag(tmp_path / 'run' / 'run_0.mcap').messages([topics.CLOCK]))
    assert [m.data for m in only] == written[topics.CLOCK]


def test_crashed_writer_leaves_a_readable_bag(tmp_path):
    """No close(): no summary, the open chunk lost, every completed chunk readable."""
    writer, written = write_bag(tmp_path / 'crash', 300, chunk_size=4096, close=False)
    writer._file.close()                     # the process died; the kernel closed the file
    info = fmt.read_metadata(tmp_path / 'crash')
    assert [t['topic_metadata']['name'] for t in info['topics_with_message_count']] == \
        [topics.CLOCK, topics.POSE]          # written when each topic was added
    bag = open_bag(tmp_path / 'crash')
    messages = list(bag.messages())
    assert 0 < len(messages) < 600
    # What was read is a prefix of what was written, per topic.
    poses = [m.data for m in messages if m.topic == topics.POSE]
    assert poses == written[topics.POSE][:len(poses)]
    (problem,) = bag.problems
    assert 'no summary, the file ends after' in problem and 'did not finish' in problem
    assert f'read {len(messages)} messages' in problem


def test_cut_file_with_summary_lost_is_read_to_the_cut(tmp_path):
    write_bag(tmp_path / 'cut', 300, chunk_size=4096)
    mcap = tmp_path / 'cut' / 'cut_0.mcap'
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) * 2 // 3])
    bag = open_bag(tmp_path / 'cut')
    messages = list(bag.messages())
    assert 0 < len(messages) < 600 and len(bag.problems) == 1


def test_corrupt_chunk_stops_with_a_count_of_what_was_lost(tmp_path):
    write_bag(tmp_path / 'bad', 300, chunk_size=4096)
    mcap = tmp_path / 'bad' / 'bad_0.mcap'
    data = bytearray(mcap.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 64] = b'\xff' * 64      # the summary is intact, a chunk is not
    mcap.write_bytes(bytes(data))
    bag = open_bag(tmp_path / 'bad')
    messages = list(bag.messages())
    assert 0 < len(messages) < 600
    (problem,) = bag.problems
    assert 'damaged' in problem and f'{600 - len(messages)} of 600 messages lost' in problem


def test_writer_refuses_an_existing_directory(tmp_path):
    with pytest.raises(BagWriteError, match='exists already'):
        BagWriter(tmp_path).create()


def test_writer_reports_a_directory_it_cannot_create(tmp_path):
    (tmp_path / 'file').write_text('')
    with pytest.raises(BagWriteError, match='cannot create the bag'):
        BagWriter(tmp_path / 'file' / 'bag').create()


def test_writer_that_fails_after_creating_the_directory_leaves_none(tmp_path, monkeypatch):
    """Check that a failed open (here: metadata.yaml cannot be written) must not block a rerun."""
    def refuse(*args):
        raise OSError(28, 'No space left on device')
    monkeypatch.setattr(fmt, 'write_metadata', refuse)
    with pytest.raises(BagWriteError, match=r'cannot create the bag \(No space left on device\)'):
        BagWriter(tmp_path / 'bag').create()
    assert not (tmp_path / 'bag').exists()


def test_empty_bag_is_a_valid_bag(tmp_path):
    writer = BagWriter(tmp_path / 'empty')
    writer.create()
    writer.close()
    writer.close()                                # twice is harmless
    with Reader(tmp_path / 'empty') as reader:
        assert reader.message_count == 0
    bag = open_bag(tmp_path / 'empty')
    assert list(bag.messages()) == [] and not bag.problems


@pytest.mark.parametrize('case, message', [('missing', 'no such file or directory'),
                                           ('empty-dir', 'not a bag'),
                                           ('not-mcap', 'not an MCAP file')])
def test_open_bag_refuses_what_is_not_a_bag(tmp_path, case, message):
    target = {'missing': tmp_path / 'missing', 'empty-dir': tmp_path,
              'not-mcap': tmp_path / 'x.mcap'}[case]
    if case == 'not-mcap':
        target.write_bytes(b'not an mcap file')
    with pytest.raises(fmt.BagFormatError, match=message):
        open_bag(target)


def test_bag_summary_counts_a_cut_bag_and_says_what_was_lost(tmp_path, capsys):
    """
    Check a killed recorder's bag: the readable part counted, what was lost said.

    Never whole.
    """
    writer, _ = write_bag(tmp_path / 'cut', 300, chunk_size=4096, close=False)
    writer._file.close()
    assert bag_summary.main([str(tmp_path / 'cut')]) == 1
    out = capsys.readouterr().out
    read = len(list(open_bag(tmp_path / 'cut').messages()))
    assert f'{read} messages on 2 topics (the readable part)' in out
    (lost,) = [line for line in out.splitlines() if 'BAG NOT WHOLE' in line]
    assert 'no summary' in lost and 'what was recorded after that is lost' in lost
    write_bag(tmp_path / 'whole', 300, chunk_size=4096)
    bag_summary.main([str(tmp_path / 'whole')])
    assert 'NOT WHOLE' not in capsys.readouterr().out


def state_stream_bag(bag_dir, count: int, repeat: int | None = None, drop: int | None = None):
    """
    ``count`` states (clock, pose, twist, wrench each).

    The wrench of state ``repeat`` written twice (a restarted publisher), or that of state ``drop``
    left out.
    """
    stamped = {'geometry_msgs/msg/TwistStamped': topics.TWIST,
               'geometry_msgs/msg/WrenchStamped': topics.WRENCH_COMMAND}
    writer = BagWriter(bag_dir, chunk_size=4096)
    writer.create()
    writer.add_topic(topics.CLOCK, 'rosgraph_msgs/msg/Clock', [QOS])
    writer.add_topic(topics.POSE, 'geometry_msgs/msg/PoseStamped', [QOS])
    for type_name, topic in stamped.items():
        writer.add_topic(topic, type_name, [QOS])
    for i in range(count):
        writer.write(topics.CLOCK, clock_bytes(i), stamp_ns_from_cdr(clock_bytes(i)))
        writer.write(topics.POSE, pose_bytes(i), stamp_ns_from_cdr(pose_bytes(i)))
        for type_name, topic in stamped.items():
            msg = fmt.message_class(type_name)()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(
                100 * 10**9 + i * STEP_NS, 10**9)
            data = serialize_message(msg)
            copies = (2 if i == repeat else 0 if i == drop else 1)
            for _ in range(copies if topic == topics.WRENCH_COMMAND else 1):
                writer.write(topic, data, stamp_ns_from_cdr(data))
    writer.close()


def test_bag_summary_tells_a_repeated_stamp_from_a_lost_message(tmp_path, capsys):
    state_stream_bag(tmp_path / 'repeat', 50, repeat=20)
    assert bag_summary.main([str(tmp_path / 'repeat')]) == 0
    out = capsys.readouterr().out
    assert ('/attitude/wrench_command: 1 stamps recorded twice (a restarted publisher served '
            'them again)') in out and 'MISSING' not in out
    state_stream_bag(tmp_path / 'drop', 50, drop=20)
    assert bag_summary.main([str(tmp_path / 'drop')]) == 1
    assert ('/attitude/wrench_command: 49 messages, expected 50 (one per state): MISSING '
            'MESSAGES') in capsys.readouterr().out


def test_tick_grid_spans_first_to_last_status_one_period_apart():
    # Statuses at 0, 0.1, 0.2 and 0.5 s (0.3 and 0.4 lost): median spacing 0.1 s.
    stamps = np.array([0, 100, 200, 500], dtype=np.int64) * 1_000_000
    assert bag_summary.tick_grid(stamps).tolist() == [t * 100_000_000 for t in range(6)]
    assert bag_summary.tick_grid(stamps[:1]).tolist() == [0]


def stamped_bytes(type_name: str, stamp_ns: int) -> bytes:
    """Return a ``type_name`` message stamped ``stamp_ns`` (its header, or a Clock's clock)."""
    msg = fmt.message_class(type_name)()
    stamp = msg.clock if type_name == 'rosgraph_msgs/msg/Clock' else msg.header.stamp
    stamp.sec, stamp.nanosec = divmod(stamp_ns, 10**9)
    return serialize_message(msg)


def tick_bag(bag_dir, ticks: int, lost: dict[str, set[int]], also_per_tick=()) -> None:
    """
    ``ticks`` guidance ticks of 10 states each (0.1 s, 10 ms apart).

    Every stream of the contract written (the sampled ones at every state) but
    /quad/ground_truth, except the messages of ``lost`` ({topic: tick indices});
    ``also_per_tick``: topics written at every tick too.
    """
    per_state = {topic: topics.TOPIC_TYPES[topic]
                 for topic in (topics.POSE, *bag_summary.PER_STATE, *bag_summary.SAMPLED)}
    per_tick = {topic: topics.TOPIC_TYPES[topic]
                for topic in (*bag_summary.PER_TICK, *also_per_tick)}
    writer = BagWriter(bag_dir, chunk_size=4096)
    writer.create()
    for topic in (*per_state, *per_tick):
        writer.add_topic(topic, topics.TOPIC_TYPES[topic], [QOS])
    for k in range(ticks * 10):
        t = k * STEP_NS
        for topic, type_name in per_state.items():
            writer.write(topic, stamped_bytes(type_name, t), t)
        if k % 10 == 0:
            for topic, type_name in per_tick.items():
                if k // 10 not in lost.get(topic, ()):
                    writer.write(topic, stamped_bytes(type_name, t), t)
    writer.close()


def test_bag_summary_counts_a_lost_status_as_a_missing_tick(tmp_path, capsys):
    """
    Statuses and active waypoints lost for ticks 3-5.

    (a restarted waypoint manager the recorder matched late): those two streams are short, the
    setpoints are not.
    """
    lost = {topics.MISSION_STATUS: {3, 4, 5}, topics.ACTIVE_WAYPOINT: {3, 4, 5}}
    tick_bag(tmp_path / 'lost', 10, lost)
    assert bag_summary.main([str(tmp_path / 'lost')]) == 1
    out = capsys.readouterr().out
    for topic in lost:
        assert f'{topic}: 7 messages, expected 10 (one per tick): MISSING MESSAGES' in out
    assert out.count('MISSING') == 2, out
    tick_bag(tmp_path / 'whole', 10, {})
    assert bag_summary.main([str(tmp_path / 'whole')]) == 0
    assert 'MISSING' not in capsys.readouterr().out


def test_bag_summary_checks_the_ground_truth_where_the_bag_has_it(tmp_path, capsys):
    """
    /quad/ground_truth at every tick but tick 4: one message missing, the bag not whole.

    A bag without the topic at all (another plant's) is whole: the test above.
    """
    tick_bag(tmp_path / 'truth', 10, {topics.GROUND_TRUTH: {4}}, (topics.GROUND_TRUTH,))
    assert bag_summary.main([str(tmp_path / 'truth')]) == 1
    out = capsys.readouterr().out
    assert (f'{topics.GROUND_TRUTH}: 9 messages, expected 10 (one per period of its own): '
            'MISSING MESSAGES') in out, out
    tick_bag(tmp_path / 'whole', 10, {}, (topics.GROUND_TRUTH,))
    assert bag_summary.main([str(tmp_path / 'whole')]) == 0


def test_real_time_summary_lists_the_setpoint_gap_on_the_tick_grid(tmp_path, capsys):
    """
    Setpoints absent for ticks 2-6 (a guidance away) and the status of tick 4 lost too.

    The gap is listed as one span, 0.2 to 0.6 s, not split where the status is missing.
    """
    away = {2, 3, 4, 5, 6}
    lost = {topic: away for topic in bag_summary.PER_TICK[2:]}
    lost[topics.MISSION_STATUS] = {4}
    tick_bag(tmp_path / 'rt', 10, lost)
    assert bag_summary.main([str(tmp_path / 'rt'), '--realtime']) == 0
    out = capsys.readouterr().out
    assert ('/guidance/thrust_setpoint: none from 0.20 to 0.60 s (real time: a node was '
            'away)') in out
    assert '/mission/status: none from 0.40 to 0.40 s (real time: a node was away)' in out
