"""
Loading flight records: the applied u from the setpoints.

A synthetic bag written as the recorder writes it (whole and cut short), and refusals of input that
does not fit.
"""

from __future__ import annotations

from mcap_bag import bag_format as fmt
from mcap_bag.bag_writer import BagWriter
from mission_analysis.flight_record import (applied_from_setpoints, from_bag, from_history,
                                            Mission, RecordError)
from mission_analysis.phases import reaching_reference
import numpy as np
import pytest
from quad_common import topics
from rclpy.serialization import serialize_message
from smc_guidance.thrust_attitude import thrust_and_attitude
from synthetic_flights import make_record, PAPER_MISSION, polyline_path


def test_applied_u_from_thrust_and_attitude():
    """Hover thrust m g upright is u = 0; F_bar back from a tilted setpoint (eq. 5)."""
    np.testing.assert_allclose(applied_from_setpoints([9.81], [[0, 0, 0, 1.0]], 1.0, 9.81),
                               [[0.0, 0.0, 0.0]], atol=1e-15)
    force = np.array([0.6, -0.3, 10.2])
    thrust, attitude = thrust_and_attitude(force, 0.4)
    u = applied_from_setpoints([thrust], [attitude], 1.2, 9.81)
    np.testing.assert_allclose(u[0], force / 1.2 - [0.0, 0.0, 9.81], atol=1e-14)


def paper_flight():
    """Return a synthetic flight of the paper mission with every tick quantity filled in."""
    mission = Mission.from_file(PAPER_MISSION)
    points = np.vstack([mission.start_position, mission.waypoints])
    record = make_record(mission, polyline_path(points, 4.0) + [0.01, -0.02, 0.0])
    m = len(record.tick_t_ns)
    rng = np.random.default_rng(5)
    tick_state = record.tick_state_index()
    s = (record.position[tick_state] - record.active_waypoint) + record.velocity[tick_state]
    record.sliding_surface = s
    record.reaching_reference = reaching_reference(record.tick_k, record.active_index, s,
                                                   mission.convergence_steps)
    record.control_input = rng.normal(0.0, 0.5, (m, 3))
    thrust, attitude = zip(*(thrust_and_attitude(mission.mass * (u + [0, 0, 9.81]), 0.0)
                             for u in record.control_input))
    record.thrust, record.attitude_setpoint = np.array(thrust), np.array(attitude)
    record.applied_control_input = record.control_input.copy()
    record.quaternion = np.tile(attitude[0], (len(record.state_t_ns), 1))
    record.wind_force = rng.uniform(-0.15, 0.15, (m, 3))
    record.status_known = True
    record.status_complete_ns = int(record.tick_t_ns[-1])
    return record


def _stamped(type_name: str, t_ns: int):
    msg = fmt.message_class(type_name)()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 10**9)
    msg.header.frame_id = topics.WORLD_FRAME
    return msg


def _vector(t_ns, values):
    msg = _stamped('geometry_msgs/msg/Vector3Stamped', t_ns)
    msg.vector.x, msg.vector.y, msg.vector.z = (float(v) for v in values)
    return msg


def record_messages(record, skip=frozenset()):
    """
    (topic, message) pairs of a record, in stamp order, as the node graph publishes them.

    Without the (topic, tick index) pairs of ``skip``.
    """
    ticks = {int(t): i for i, t in enumerate(record.tick_t_ns)}
    for n, t in enumerate(record.state_t_ns):
        pose = _stamped('geometry_msgs/msg/PoseStamped', t)
        p, q = pose.pose.position, pose.pose.orientation
        p.x, p.y, p.z = (float(v) for v in record.position[n])
        q.x, q.y, q.z, q.w = (float(v) for v in record.quaternion[n])
        twist = _stamped('geometry_msgs/msg/TwistStamped', t)
        v = twist.twist.linear
        v.x, v.y, v.z = (float(c) for c in record.velocity[n])
        yield topics.POSE, pose
        yield topics.TWIST, twist
        i = ticks.get(int(t))
        if i is None:
            continue
        yield from ((topic, message) for topic, message in tick_messages(record, i, t)
                    if (topic, i) not in skip)


def tick_messages(record, i, t):
    """Return the messages the graph publishes at tick i (stamp t)."""
    yield topics.WIND, _vector(t, record.wind_force[i])
    active = _stamped('geometry_msgs/msg/PointStamped', t)
    active.point.x, active.point.y, active.point.z = (float(c) for c in
                                                      record.active_waypoint[i])
    yield topics.ACTIVE_WAYPOINT, active
    status = _stamped('diagnostic_msgs/msg/DiagnosticArray', t)
    entry = fmt.message_class('diagnostic_msgs/msg/DiagnosticStatus')()
    pair = fmt.message_class('diagnostic_msgs/msg/KeyValue')()
    pair.key = 'complete'
    pair.value = 'true' if t >= record.status_complete_ns else 'false'
    entry.values = [pair]
    status.status = [entry]
    yield topics.MISSION_STATUS, status
    setpoint = _stamped('geometry_msgs/msg/QuaternionStamped', t)
    sq = setpoint.quaternion
    sq.x, sq.y, sq.z, sq.w = (float(c) for c in record.attitude_setpoint[i])
    yield topics.ATTITUDE_SETPOINT, setpoint
    yield topics.THRUST_SETPOINT, _vector(t, [0.0, 0.0, record.thrust[i]])
    yield topics.SLIDING_SURFACE, _vector(t, record.sliding_surface[i])
    yield topics.CONTROL_INPUT, _vector(t, record.control_input[i])


def write_bag(record, bag_dir, close: bool = True, chunk_size: int = 64 * 1024,
              skip=frozenset()) -> None:
    writer = BagWriter(bag_dir, chunk_size=chunk_size)
    writer.create()
    for topic, type_name in topics.TOPIC_TYPES.items():
        writer.add_topic(topic, type_name)
    for topic, message in record_messages(record, skip):
        stamp = message.header.stamp
        writer.write(topic, serialize_message(message), stamp.sec * 10**9 + stamp.nanosec)
    if close:
        writer.close()


ARRAYS = ('state_t_ns', 'position', 'velocity', 'quaternion', 'tick_t_ns', 'tick_k',
          'active_index', 'active_waypoint', 'sliding_surface', 'reaching_reference',
          'control_input', 'thrust', 'attitude_setpoint', 'wind_t_ns', 'wind_force')


@pytest.fixture(scope='module')
def flight_and_bag(tmp_path_factory):
    record = paper_flight()
    bag = tmp_path_factory.mktemp('synthetic') / 'bag'
    write_bag(record, bag)
    return record, bag


def test_bag_round_trip_gives_the_record_back(flight_and_bag):
    record, bag = flight_and_bag
    loaded = from_bag(bag, PAPER_MISSION)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(loaded, name), getattr(record, name), name)
    np.testing.assert_allclose(loaded.applied_control_input, record.applied_control_input,
                               rtol=0, atol=1e-12)
    assert loaded.status_known and loaded.status_complete_ns == record.status_complete_ns
    assert loaded.problems == ()


def _odometry(t_ns: int, position, quaternion, body_velocity):
    msg = _stamped('nav_msgs/msg/Odometry', t_ns)
    msg.child_frame_id = topics.BODY_FRAME
    p, q, v = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist.linear
    p.x, p.y, p.z = (float(c) for c in position)
    q.x, q.y, q.z, q.w = (float(c) for c in quaternion)
    v.x, v.y, v.z = (float(c) for c in body_velocity)
    return msg


def test_a_measured_flight_gives_what_the_guidance_read_and_the_truth(flight_and_bag, tmp_path):
    """
    /quad/pose and /quad/twist measured (offset), /quad/ground_truth true, as quad_sim_node.

    The odometry (the steps' states) turned by a quarter turn about z to say that the truth
    comes from /quad/ground_truth: R(q)^T v there, rotated back, is the world velocity. The
    recorder lost tick 3's /quad/pose: what the guidance read there is the tick's state.
    """
    record, _ = flight_and_bag
    offset_p, offset_v = np.array([0.03, -0.01, 0.02]), np.array([-0.05, 0.0, 0.01])
    turned = np.array([0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)])   # 90 deg about z
    upright = np.array([0.0, 0.0, 0.0, 1.0])
    ticks = {int(t): i for i, t in enumerate(record.tick_t_ns)}
    writer = BagWriter(tmp_path / 'bag')
    writer.create()
    for topic, type_name in topics.TOPIC_TYPES.items():
        writer.add_topic(topic, type_name)
    for n, t in enumerate(record.state_t_ns):
        p, v = record.position[n], record.velocity[n]
        body = [v[1], -v[0], v[2]]   # R(turned)^T v
        messages = [(topics.ODOMETRY, _odometry(t, p, turned, body))]
        i = ticks.get(int(t))
        if i is not None:
            pose = _stamped('geometry_msgs/msg/PoseStamped', t)
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = p + offset_p
            twist = _stamped('geometry_msgs/msg/TwistStamped', t)
            twist.twist.linear.x, twist.twist.linear.y, twist.twist.linear.z = v + offset_v
            messages += [(topics.POSE, pose)] if i != 3 else []
            messages += [(topics.TWIST, twist), (topics.GROUND_TRUTH, _odometry(t, p, upright, v))]
            messages += list(tick_messages(record, i, t))
        for topic, message in messages:
            writer.write(topic, serialize_message(message), int(t))
    writer.close()
    loaded = from_bag(tmp_path / 'bag', PAPER_MISSION)
    at_ticks = record.tick_state_index()
    np.testing.assert_array_equal(loaded.true_position, record.position[at_ticks])
    np.testing.assert_array_equal(loaded.true_velocity, record.velocity[at_ticks])
    read = record.position[at_ticks] + offset_p
    read[3] = record.position[at_ticks[3]]
    np.testing.assert_array_equal(loaded.measured_position, read)
    assert len(loaded.problems) == 1 and '1 of' in loaded.problems[0], loaded.problems
    np.testing.assert_array_equal(loaded.measured_velocity, record.velocity[at_ticks] + offset_v)
    # the steps' velocity from the turned odometry: rotation and back, rounding only
    np.testing.assert_allclose(loaded.velocity, record.velocity, rtol=0, atol=1e-12)


def test_ticks_without_some_messages_are_rebuilt_or_left_out(flight_and_bag, tmp_path):
    """
    Check that the recorder lost /waypoints/active of the first two ticks.

    (a latched topic matched late), s_k of the tick where a phase starts and u_k of another: the
    active waypoint comes from eq. 19 on the states, s_0 from eq. 12, and only the tick without u_k
    is left out.
    """
    record, _ = flight_and_bag
    switch = int(np.flatnonzero(np.diff(record.active_index))[1]) + 1
    skip = {(topics.ACTIVE_WAYPOINT, 0), (topics.ACTIVE_WAYPOINT, 1),
            (topics.ACTIVE_WAYPOINT, switch), (topics.SLIDING_SURFACE, switch),
            (topics.CONTROL_INPUT, 7)}
    write_bag(record, tmp_path / 'bag', skip=skip)
    loaded = from_bag(tmp_path / 'bag', PAPER_MISSION)
    kept = np.ones(len(record.tick_t_ns), dtype=bool)
    kept[[7, switch]] = False
    for name in ('tick_t_ns', 'active_index', 'sliding_surface', 'reaching_reference',
                 'control_input'):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(record, name)[kept], name)
    assert len(loaded.problems) == 2, loaded.problems
    assert loaded.problems[0].startswith(f'{topics.ACTIVE_WAYPOINT}: 3 of ')
    assert 'inferred from the states with eq. 19' in loaded.problems[0]
    assert loaded.problems[1].startswith('2 of ')


def test_truncated_bag_gives_the_readable_part_and_says_what_was_lost(flight_and_bag,
                                                                      tmp_path):
    record, _ = flight_and_bag
    bag = tmp_path / 'killed'
    write_bag(record, bag, close=False)           # a recorder killed: the open chunk is lost
    loaded = from_bag(bag, PAPER_MISSION)
    n = len(loaded.state_t_ns)
    assert 0 < n < len(record.state_t_ns)
    np.testing.assert_array_equal(loaded.state_t_ns, record.state_t_ns[:n])
    np.testing.assert_array_equal(loaded.position, record.position[:n])
    assert any('no summary' in p and 'lost' in p for p in loaded.problems), loaded.problems
    assert loaded.status_complete_ns is None      # the completing status was in the lost part


def test_a_config_of_another_mission_is_refused(flight_and_bag, tmp_path):
    _, bag = flight_and_bag
    other = tmp_path / 'other.yaml'
    other.write_text(PAPER_MISSION.read_text().replace('3.0, 3.0, 3.0,  6.0',
                                                       '3.0, 3.5, 3.0,  6.0'))
    with pytest.raises(RecordError, match='does the config belong to this flight'):
        from_bag(bag, other)


def test_a_file_that_is_not_a_history_is_refused(tmp_path):
    bogus = tmp_path / 'history.npz'
    bogus.write_text('not a zip')
    with pytest.raises(RecordError, match='cannot read it as a .npz history'):
        from_history(bogus, PAPER_MISSION)
    np.savez(tmp_path / 'partial.npz', step_time_ns=np.zeros(3))
    with pytest.raises(RecordError, match='missing step_position'):
        from_history(tmp_path / 'partial.npz', PAPER_MISSION)
