"""
Bad and stale inputs (issue 5, points 2 and 3): one node under test, fed by the test.

Each test starts one installed node executable with the paper mission's parameter file and
drives it through its topics from a :class:`TopicDriver` in the test process: a message with
NaN/inf or a wrong ``frame_id`` is rejected with a warning and the last valid input stands in
for it (the tick is still served), a stamp going backwards is dropped with a warning; the
attitude PD in real-time mode holds a level attitude at hover thrust once setpoints stop for
``setpoint_timeout`` and reports setpoints that come late; the guidance says it is not
publishing once the state stops; the PD and the waypoint manager name a state missed in
flight and catch up on it from the publisher's history. Expected
numbers are derived by hand in the comments: the PD torque is sat(K_p e - K_d omega) with
K_p = 40 N m/rad, K_d = 2 N m s/rad, limits [1, 1, 0.1] N m (config/paper_mission.yaml);
a rotation by a about the body x axis from the measured attitude gives e = [2 sin(a/2), 0, 0].
The guidance's sliding surface is s = (r - w) + v (eq. 12, sigma = [I3 I3]^T).
"""

from __future__ import annotations

import math
import re

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import (
    PointStamped, PoseStamped, QuaternionStamped, TwistStamped, Vector3Stamped, WrenchStamped)
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from quad_common import topics
from quad_common.ros_conversions import point, quaternion, ros_time, vector3, xyz
from std_msgs.msg import Header
from support.processes import LoggedProcess, logs
from support.topic_driver import TopicDriver

TICK_NS = 100_000_000    # guidance period T = 0.1 s (Table 2)
STEP_NS = 10_000_000     # state stream and PD at 100 Hz
START_TIMEOUT_S = 60.0   # process start + discovery: a few s idle; generous for 2 busy cores
REPLY_TIMEOUT_S = 10.0   # one message through the node under test
# A state missed in flight: the node catches up 1 s after its wait began (CATCH_UP_AGAIN_S),
# its catch-up subscription must discover the new publisher (a few s on 2 busy cores) and
# hands the message over 0.5 s later (CATCH_UP_DELAY_S): a generous bound on that chain.
CATCH_UP_TIMEOUT_S = 30.0
KP, KD = 40.0, 2.0       # PD gains (Section 4.1)
HOVER_THRUST = 9.81      # N, the PD's hover_thrust parameter (m g of Table 1)
NAN, INF = float('nan'), float('inf')
LEVEL = (0.0, 0.0, 0.0, 1.0)

PD_FEEDS = {topics.ODOMETRY: Odometry,
            topics.ATTITUDE_SETPOINT: QuaternionStamped, topics.THRUST_SETPOINT: Vector3Stamped}
PD_OUT = {topics.WRENCH_COMMAND: WrenchStamped}
GUIDANCE_FEEDS = {topics.POSE: PoseStamped, topics.TWIST: TwistStamped,
                  topics.ACTIVE_WAYPOINT: PointStamped}
AS_CONSUMER = 'smc_guidance_node:setpoint_consumers:=[test_driver]'  # the driver hears them
# The same for the waypoint manager's replies: its first tick waits until the driver's
# subscriptions are in its view of the graph. Without it the manager may answer before it
# knows them (the driver saw the manager's publishers first), and its replies never reach
# the driver's volatile subscriptions (this test failed once in a loaded run before).
STATUS_TO_DRIVER = 'waypoint_manager_node:status_consumers:=[test_driver]'
GUIDANCE_OUT = {topics.SLIDING_SURFACE: Vector3Stamped, topics.THRUST_SETPOINT: Vector3Stamped,
                topics.ATTITUDE_SETPOINT: QuaternionStamped}


def roll(angle: float, yaw: float = 0.0) -> tuple[float, float, float, float]:
    """Return the quaternion [x, y, z, w] of a roll by ``angle`` about the yawed body x."""
    sx, cx = math.sin(angle / 2), math.cos(angle / 2)
    sz, cz = math.sin(yaw / 2), math.cos(yaw / 2)
    return (cz * sx, sz * sx, cx * sz, cz * cx)


def header(t: int, frame: str = topics.WORLD_FRAME) -> Header:
    return Header(stamp=ros_time(t), frame_id=frame)


def pose(t: int, position=(0.0, 0.0, 3.0), orientation=LEVEL,
         frame: str = topics.WORLD_FRAME) -> PoseStamped:
    msg = PoseStamped(header=header(t, frame))
    msg.pose.position = point(position)
    msg.pose.orientation = quaternion(orientation)
    return msg


def twist(t: int, linear=(0.0, 0.0, 0.0), angular=(0.0, 0.0, 0.0)) -> TwistStamped:
    msg = TwistStamped(header=header(t))
    msg.twist.linear = vector3(linear)
    msg.twist.angular = vector3(angular)
    return msg


def attitude_setpoint(t: int, q, frame: str = topics.WORLD_FRAME) -> QuaternionStamped:
    return QuaternionStamped(header=header(t, frame), quaternion=quaternion(q))


def thrust_setpoint(t: int, thrust: float) -> Vector3Stamped:
    return Vector3Stamped(header=header(t, topics.BODY_FRAME),
                          vector=vector3([0.0, 0.0, thrust]))


def waypoint(t: int, w, frame: str = topics.WORLD_FRAME) -> PointStamped:
    return PointStamped(header=header(t, frame), point=point(w))


@pytest.fixture
def start_node(ros_env, ros_executable, repo_root):
    """
    Return a starter of the node under test.

    Called as ``start_node(package, node, params, feeds, collects)``.

    The node under test started with the paper mission's parameters plus ``params``
    (``name:=value``), and a driver whose publishers and subscriptions have all matched it.
    """
    started: list[tuple[LoggedProcess, TopicDriver]] = []

    def start(package: str, node: str, params: tuple[str, ...], feeds: dict, collects: dict
              ) -> tuple[LoggedProcess, TopicDriver]:
        process = LoggedProcess(node, [
            ros_executable(package, node), '--ros-args', '--params-file',
            repo_root / 'config/paper_mission.yaml', *[a for p in params for a in ('-p', p)]],
            ros_env)
        driver = TopicDriver(ros_env, feeds, collects)
        started.append((process, driver))
        unmatched = driver.wait_matched(START_TIMEOUT_S)
        assert not unmatched, f'not matched with {node}: {unmatched}\n{logs(process)}'
        return process, driver

    yield start
    for process, driver in started:
        driver.close()
        if process.interrupt(10) is None:
            process.kill()


def reply(process: LoggedProcess, driver: TopicDriver, topic: str, t: int):
    """
    Return what the node under test published on ``topic`` stamped ``t``.

    (fails after a timeout).
    """
    msg = driver.wait_for(topic, t, REPLY_TIMEOUT_S)
    assert msg is not None, (f'nothing on {topic} stamped {t / 1e9:.2f} s; got '
                             f'{driver.stamps(topic)}\n{logs(process)}')
    return msg


def assert_logged(process: LoggedProcess, text: str) -> None:
    assert process.wait_for_line(text, REPLY_TIMEOUT_S), f'no {text!r}\n{logs(process)}'


def assert_wrench(wrench: WrenchStamped, thrust: float, torque) -> None:
    assert wrench.header.frame_id == topics.BODY_FRAME
    np.testing.assert_allclose(xyz(wrench.wrench.force), [0.0, 0.0, thrust], rtol=1e-12)
    np.testing.assert_allclose(xyz(wrench.wrench.torque), torque, rtol=1e-9, atol=1e-12)


def feed_pd_state(driver: TopicDriver, t: int, orientation=LEVEL, rates=(0.0, 0.0, 0.0)) -> None:
    """Publish the PD's state: /quad/odometry, world -> base_link, the body rates in its twist."""
    msg = Odometry(header=header(t), child_frame_id=topics.BODY_FRAME)
    msg.pose.pose.position = point((0.0, 0.0, 3.0))
    msg.pose.pose.orientation = quaternion(orientation)
    msg.twist.twist.angular = vector3(rates)
    driver.publish(topics.ODOMETRY, msg)


def feed_pd_setpoints(driver: TopicDriver, t: int, attitude, thrust: float,
                      attitude_frame: str = topics.WORLD_FRAME) -> None:
    driver.publish(topics.ATTITUDE_SETPOINT, attitude_setpoint(t, attitude, attitude_frame))
    driver.publish(topics.THRUST_SETPOINT, thrust_setpoint(t, thrust))


def test_pd_keeps_the_last_valid_setpoints_and_rates_and_drops_a_backwards_state(start_node):
    pd, driver = start_node('smc_guidance', 'attitude_pd_node', (), PD_FEEDS, PD_OUT)
    rates = (0.1, -0.2, 0.02)   # rad/s: -K_d omega = [-0.2, 0.4, -0.04] N m
    # Tick 0: level vehicle, setpoint rolled by 0.02 rad: e = [2 sin 0.01, 0, 0].
    feed_pd_state(driver, 0, LEVEL, rates)
    feed_pd_setpoints(driver, 0, roll(0.02), 7.5)
    assert_wrench(reply(pd, driver, topics.WRENCH_COMMAND, 0), 7.5,
                  [KP * 2 * math.sin(0.01) - 0.2, 0.4, -0.04])

    # Tick 0.1 s: rates with an inf, an attitude setpoint in the body frame (pitched 0.3 rad),
    # a NaN thrust: the last valid rates, attitude and thrust stand in. The vehicle rolled
    # by 0.01 rad, so e = [2 sin 0.005, 0, 0] towards the held 0.02 rad setpoint.
    feed_pd_state(driver, TICK_NS, roll(0.01), (INF, 0.0, 0.0))
    feed_pd_setpoints(driver, TICK_NS, (0.0, math.sin(0.15), 0.0, math.cos(0.15)), NAN,
                      attitude_frame=topics.BODY_FRAME)
    assert_wrench(reply(pd, driver, topics.WRENCH_COMMAND, TICK_NS), 7.5,
                  [KP * 2 * math.sin(0.005) - 0.2, 0.4, -0.04])
    assert_logged(pd, 'rejected /guidance/thrust_setpoint: non-finite values nan stamped '
                      '0.100 s: keeping the last valid input')
    assert_logged(pd, "rejected /guidance/attitude_setpoint: frame_id 'base_link' (expected "
                      "'world') stamped 0.100 s: keeping the last valid input")
    assert_logged(pd, 'rejected /quad/odometry: non-finite values [inf, 0.0, 0.0] stamped '
                      '0.100 s')

    # A state stamped 0.05 s after 0.1 s: dropped, no wrench for it. The next state (0.11 s,
    # between ticks) is served with the setpoints held from 0.1 s: e = [2 sin 0.01, 0, 0].
    feed_pd_state(driver, TICK_NS // 2)
    feed_pd_state(driver, TICK_NS + STEP_NS)
    assert_wrench(reply(pd, driver, topics.WRENCH_COMMAND, TICK_NS + STEP_NS), 7.5,
                  [KP * 2 * math.sin(0.01), 0.0, 0.0])
    assert driver.stamps(topics.WRENCH_COMMAND) == [0, TICK_NS, TICK_NS + STEP_NS], logs(pd)
    assert_logged(pd, 'rejected /quad/odometry: stamp 0.050 s goes backwards (last 0.100 s): '
                      'dropped')


def test_pd_in_real_time_holds_level_at_hover_thrust_once_setpoints_stop(start_node):
    pd, driver = start_node('smc_guidance', 'attitude_pd_node', (
        'attitude_pd_node:lockstep:=false',), PD_FEEDS, PD_OUT)
    heading = 0.5                   # rad: the vehicle is level, yawed, at rest
    vehicle = roll(0.0, heading)
    tilted = roll(0.02, heading)    # 0.02 rad about the yawed body x: e = [2 sin 0.01, 0, 0]
    held_torque = [KP * 2 * math.sin(0.01), 0.0, 0.0]
    feed_pd_setpoints(driver, 0, tilted, 5.0)
    wrenches = {}
    for k in range(131):            # states every 10 ms up to 1.3 s
        if k == 121:                # fresh setpoints, stamped 1.3 s, sent at 1.2 s
            feed_pd_setpoints(driver, 13 * TICK_NS, tilted, 6.0)
        feed_pd_state(driver, k * STEP_NS, vehicle)
        # Served from the first state after the setpoints came; they may reach the PD after
        # its first states (discovery, slower on busy cores): up to 0.2 s a state is waited
        # for a first wrench until the state of 0.5 s, the last one before the hold that the
        # test checks (from 0.51 s).
        if wrenches or k >= 50:
            wrenches[k] = reply(pd, driver, topics.WRENCH_COMMAND, k * STEP_NS)
        else:
            first = driver.wait_for(topics.WRENCH_COMMAND, k * STEP_NS, 0.2)
            if first is not None:
                wrenches[k] = first
    # setpoint_timeout 0.5 s: the setpoints of t = 0 hold while t - 0 <= 0.5 s; those of
    # 1.3 s take over at 1.3 s, not before.
    for k, wrench in wrenches.items():
        if k <= 50:
            assert_wrench(wrench, 5.0, held_torque)
        elif k < 130:   # level at the vehicle's heading: zero error, zero rates, zero torque
            assert_wrench(wrench, HOVER_THRUST, [0.0, 0.0, 0.0])
        else:
            assert_wrench(wrench, 6.0, held_torque)
    assert_logged(pd, 'no setpoints since t = 0.00 s (timeout 0.5 s): holding a level attitude '
                      'at hover thrust 9.81 N from t = 0.510 s')
    # The hold lasted from 0.51 s to 1.3 s.
    assert_logged(pd, 'setpoints back at t = 1.30 s: failsafe hold of 0.79 s ended')


def test_pd_in_real_time_publishes_nothing_before_the_first_setpoints(start_node):
    """Check that a guidance that starts late (its first tick after 0) must not stall the PD."""
    pd, driver = start_node('smc_guidance', 'attitude_pd_node', (
        'attitude_pd_node:lockstep:=false',), PD_FEEDS, PD_OUT)
    for k in range(5):
        feed_pd_state(driver, k * STEP_NS)
    feed_pd_setpoints(driver, 5 * STEP_NS, LEVEL, 5.0)
    # The states keep coming, as in real time; the setpoints (other topics) may reach the PD
    # after some of them, which then get no wrench either.
    for k in range(5, 305):
        feed_pd_state(driver, k * STEP_NS)
        if driver.wait_for(topics.WRENCH_COMMAND, k * STEP_NS, 0.05) is not None:
            break
    stamps = driver.stamps(topics.WRENCH_COMMAND)
    assert stamps and stamps[0] >= 5 * STEP_NS, f'{stamps}\n{logs(pd)}'  # none before them
    assert_wrench(reply(pd, driver, topics.WRENCH_COMMAND, stamps[0]), 5.0, [0.0, 0.0, 0.0])


def test_pd_in_real_time_warns_of_late_setpoints_and_sums_up_their_latency(start_node):
    """Setpoints stamped 0.10 s sent after the state of 0.14 s: applied, and reported late."""
    pd, driver = start_node('smc_guidance', 'attitude_pd_node', (
        'attitude_pd_node:lockstep:=false',), PD_FEEDS, PD_OUT)
    feed_pd_setpoints(driver, 0, LEVEL, 5.0)
    served = False
    for k in range(40):             # states every 10 ms up to 0.39 s
        if k == 15:                 # the setpoints of tick 1 come after the state of 0.14 s
            feed_pd_setpoints(driver, TICK_NS, LEVEL, 6.0)
        feed_pd_state(driver, k * STEP_NS)
        # Before the first wrench (discovery): the setpoints of 0 may come only by the PD's
        # catch-up, 0.5 s (wall) late; at 0.2 s a state, four states went by first once in a
        # fresh-clone run (40 ms late: a warning, which throttled the one this test reads).
        served = driver.wait_for(topics.WRENCH_COMMAND, k * STEP_NS,
                                 REPLY_TIMEOUT_S if served else 1.0) is not None
    # Every wrench is in once the last one is (one topic, reliable, in order).
    thrusts = {t // STEP_NS: driver.wait_for(topics.WRENCH_COMMAND, t, 0.0).wrench.force.z
               for t in driver.stamps(topics.WRENCH_COMMAND)}
    # Latency = the first state a setpoint acts on minus its stamp, read off the wrenches.
    first_5, first_6 = (min(k for k, f in thrusts.items() if f == v) for v in (5.0, 6.0))
    assert first_6 >= 15 and all(thrusts[k] == 6.0 for k in thrusts if k >= first_6), thrusts
    late_ms = (first_6 * STEP_NS - TICK_NS) / 1e6        # >= 50 ms: above the 30 ms warning
    assert_logged(pd, f'setpoints stamped 0.10 s first applied at {first_6 / 100:.3f} s: '
                      f'{late_ms:.0f} ms late (warning above 30 ms')
    assert pd.interrupt(REPLY_TIMEOUT_S) == 0, logs(pd)
    latencies_ms = [first_5 * STEP_NS / 1e6, late_ms]
    above = sum(v > 30.0 for v in latencies_ms)
    assert (f'setpoint latency over 2 setpoints: median {np.median(latencies_ms):.0f} ms'
            in pd.log), logs(pd)
    assert f'max {max(latencies_ms):.0f} ms of sim time; {above} above 30 ms' in pd.log


def feed_tick(driver: TopicDriver, k: int, position, velocity, w,
              waypoint_frame: str = topics.WORLD_FRAME) -> None:
    t = k * TICK_NS
    driver.publish(topics.POSE, pose(t, position))
    driver.publish(topics.TWIST, twist(t, linear=velocity))
    driver.publish(topics.ACTIVE_WAYPOINT, waypoint(t, w, waypoint_frame))


def assert_setpoints(process: LoggedProcess, driver: TopicDriver, k: int, surface) -> None:
    """Assert the tick's setpoints are published, finite, and s_k is the hand-derived one."""
    t = k * TICK_NS
    np.testing.assert_allclose(
        xyz(reply(process, driver, topics.SLIDING_SURFACE, t).vector), surface, atol=1e-12)
    thrust = reply(process, driver, topics.THRUST_SETPOINT, t).vector
    attitude = reply(process, driver, topics.ATTITUDE_SETPOINT, t).quaternion
    values = [*xyz(thrust), attitude.x, attitude.y, attitude.z, attitude.w]
    assert np.all(np.isfinite(values)), f'tick {k}: {values}\n{logs(process)}'


def test_guidance_keeps_the_last_valid_input_and_says_when_the_state_stops(start_node):
    guidance, driver = start_node('smc_guidance', 'smc_guidance_node', (
        'smc_guidance_node:peer_timeout:=1.0', AS_CONSUMER), GUIDANCE_FEEDS, GUIDANCE_OUT)
    w1 = (0.0, 0.0, 3.0)
    feed_tick(driver, 0, (1.0, 2.0, 3.0), (0.1, 0.2, 0.3), w1)
    assert_setpoints(guidance, driver, 0, [1.1, 2.2, 0.3])
    # Tick 1: NaN in the pose: the pose of tick 0 stands in, s = (1, 2, 0) + (0.2, 0, 0).
    feed_tick(driver, 1, (NAN, 2.0, 3.0), (0.2, 0.0, 0.0), w1)
    assert_setpoints(guidance, driver, 1, [1.2, 2.0, 0.0])
    assert_logged(guidance, 'rejected /quad/pose: non-finite values [nan, 2.0, 3.0] stamped '
                            '0.100 s: keeping the last valid input')
    # Tick 2: a waypoint in another frame: w1 stands in, s = (0.5, 0, 3) - w1.
    feed_tick(driver, 2, (0.5, 0.0, 3.0), (0.0, 0.0, 0.0), (9.0, 9.0, 9.0), 'map')
    assert_setpoints(guidance, driver, 2, [0.5, 0.0, 0.0])
    assert_logged(guidance, "rejected /waypoints/active: frame_id 'map' (expected 'world') "
                            'stamped 0.200 s: keeping the last valid input')
    # Tick 1 again, after tick 2: dropped (the pose and waypoint warnings are throttled).
    feed_tick(driver, 1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), w1)
    feed_tick(driver, 3, (0.0, 0.0, 2.0), (0.0, 0.0, 0.5), w1)
    assert_setpoints(guidance, driver, 3, [0.0, 0.0, -0.5])
    served = driver.stamps(topics.SLIDING_SURFACE)
    assert served == [0, TICK_NS, 2 * TICK_NS, 3 * TICK_NS], logs(guidance)
    assert_logged(guidance, 'rejected /quad/twist: stamp 0.100 s goes backwards (last 0.200 s):'
                            ' dropped')

    # No tick 4: once peer_timeout (1 s of wall time) has passed since tick 3, the guidance
    # names the inputs of the tick it waits for (the one after the last served) and how long
    # it waited, never less than the timeout (a busy machine can only make it later).
    assert_logged(guidance, 'not publishing setpoints: no /quad/pose, /quad/twist, '
                            '/waypoints/active stamped 0.40 s (waited ')
    waited = re.search(r'stamped 0\.40 s \(waited (\d+) s of wall time\)', guidance.log)
    assert waited and int(waited.group(1)) >= 1, logs(guidance)
    assert driver.stamps(topics.SLIDING_SURFACE) == served
    assert 'started mid-mission' not in guidance.log


def test_guidance_started_mid_mission_says_so_and_starts_a_reaching_phase(start_node):
    guidance, driver = start_node('smc_guidance', 'smc_guidance_node', (AS_CONSUMER,),
                                  GUIDANCE_FEEDS, GUIDANCE_OUT)
    feed_tick(driver, 50, (1.0, 0.0, 2.0), (0.0, 0.5, 0.0), (3.0, 0.0, 3.0))
    assert_setpoints(guidance, driver, 50, [-2.0, 0.5, -1.0])
    assert_logged(guidance, 'started mid-mission at t = 5.00 s: a fresh reaching phase from '
                            'where the vehicle is')
    assert_logged(guidance, 'reaching phase towards [3.0, 0.0, 3.0] from k = 50, '
                            's_0 = [-2.0, 0.5, -1.0] m')


def test_guidance_waits_for_its_setpoint_consumers_then_serves_the_newest_tick(
        start_node, ros_env):
    """
    No reaching phase while nobody applies the setpoints (a restart before the PD matched).

    Ticks wait; once the consumer (default: attitude_pd_node) has matched, only the newest is
    computed.
    """
    guidance, driver = start_node('smc_guidance', 'smc_guidance_node', (), GUIDANCE_FEEDS,
                                  GUIDANCE_OUT)
    for k in (50, 51):
        feed_tick(driver, k, (1.0, 0.0, 2.0), (0.0, 0.5, 0.0), (3.0, 0.0, 3.0))
    assert guidance.wait_for_line("waiting for ['attitude_pd_node'] to subscribe to the "
                                  'setpoints before the first tick', REPLY_TIMEOUT_S), \
        logs(guidance)
    assert driver.stamps(topics.THRUST_SETPOINT) == []
    consumer = TopicDriver(ros_env, {}, {topics.ATTITUDE_SETPOINT: QuaternionStamped,
                                         topics.THRUST_SETPOINT: Vector3Stamped},
                           name='attitude_pd_node')
    try:
        assert consumer.wait_for(topics.THRUST_SETPOINT, 51 * TICK_NS, REPLY_TIMEOUT_S), \
            logs(guidance)
        assert driver.wait_for(topics.THRUST_SETPOINT, 51 * TICK_NS, REPLY_TIMEOUT_S)
        assert driver.stamps(topics.THRUST_SETPOINT) == [51 * TICK_NS]   # tick 50 skipped
        assert_logged(guidance, 'started mid-mission at t = 5.10 s')
    finally:
        consumer.close()


def status_message(status: DiagnosticArray) -> str:
    return status.status[0].message


def test_waypoint_manager_judges_a_nan_pose_with_the_last_valid_one(start_node):
    # w1 and w2 0.4 m apart: a position 0.2 m from both lies in both detection spheres
    # (radius 0.5 m), so w2 is detected at the next tick if that tick's position is it again.
    manager, driver = start_node('waypoint_manager', 'waypoint_manager_node', (
        'waypoint_manager_node:waypoints:=[0.0, 0.0, 3.0, 0.4, 0.0, 3.0, 5.0, 0.0, 3.0]',
        STATUS_TO_DRIVER),
        {topics.POSE: PoseStamped, topics.TWIST: TwistStamped},
        {topics.ACTIVE_WAYPOINT: PointStamped, topics.MISSION_STATUS: DiagnosticArray})
    active, status = [], []
    for k, position in ((0, (0.2, 0.0, 3.0)), (1, (NAN, NAN, NAN))):
        # Paced by the replies: a tick sent before the manager has matched the driver's
        # publishers reaches it only from their history, which its catch-up takes the latest
        # of (seen in loaded runs with both ticks sent at once: tick 0 never judged).
        driver.publish(topics.POSE, pose(k * TICK_NS, position))
        driver.publish(topics.TWIST, twist(k * TICK_NS))
        active.append(xyz(reply(manager, driver, topics.ACTIVE_WAYPOINT, k * TICK_NS).point)
                      .tolist())
        status.append(status_message(reply(manager, driver, topics.MISSION_STATUS,
                                           k * TICK_NS)))
    assert active == [[0.4, 0.0, 3.0], [5.0, 0.0, 3.0]], logs(manager)
    assert status == ['pursuing w2 of 3', 'pursuing w3 of 3'], logs(manager)
    assert_logged(manager, 'w2 detected at t = 0.10 s (k = 1)')
    assert_logged(manager, 'rejected /quad/pose: non-finite values [nan, nan, nan] stamped '
                           '0.100 s: keeping the last valid input')


def restarted_plant(ros_env, feeds: dict, sends) -> TopicDriver:
    """
    Return a new plant driver that has run ``sends(driver)`` at once, before any match.

    What a state lost in flight looks like to the node under test, made on purpose: the
    plant's publisher is new and publishes before the node's volatile subscription has
    matched it, so that subscription never delivers the state; only the new publisher's
    transient-local history holds it. (Without the catch-up on a missing state the lockstep
    loop waited for it for good: CI once, 120 s at 18.1 s of the bag-fault mission.)
    """
    plant = TopicDriver(ros_env, feeds, {}, name='plant')
    sends(plant)
    return plant


def test_pd_names_a_state_missed_in_flight_and_catches_up_on_it(start_node, ros_env):
    pd, driver = start_node('smc_guidance', 'attitude_pd_node', (
        'attitude_pd_node:peer_timeout:=1.0',),
        {topics.ATTITUDE_SETPOINT: QuaternionStamped, topics.THRUST_SETPOINT: Vector3Stamped},
        PD_OUT)
    plant = TopicDriver(ros_env, {topics.ODOMETRY: Odometry}, {}, name='plant')
    try:
        assert not plant.wait_matched(START_TIMEOUT_S), logs(pd)
        feed_pd_state(plant, 0)
        feed_pd_setpoints(driver, 0, LEVEL, 7.5)
        assert_wrench(reply(pd, driver, topics.WRENCH_COMMAND, 0), 7.5, [0.0, 0.0, 0.0])
    finally:
        plant.close()
    plant = restarted_plant(ros_env, {topics.ODOMETRY: Odometry},
                            lambda p: feed_pd_state(p, STEP_NS, roll(0.01)))
    try:
        wrench = driver.wait_for(topics.WRENCH_COMMAND, STEP_NS, CATCH_UP_TIMEOUT_S)
        assert wrench is not None, logs(pd)
        assert_logged(pd, 'no /quad/odometry after the one stamped 0.000 s (is quad_sim_node '
                          'running?)')
        # Between ticks: the level setpoint of tick 0 held, the vehicle rolled by 0.01 rad:
        # e = [-2 sin 0.005, 0, 0], torque K_p e.
        assert_wrench(wrench, 7.5, [-KP * 2 * math.sin(0.005), 0.0, 0.0])
    finally:
        plant.close()


def test_waypoint_manager_names_a_state_missed_in_flight_and_catches_up_on_it(
        start_node, ros_env):
    manager, driver = start_node('waypoint_manager', 'waypoint_manager_node', (
        STATUS_TO_DRIVER, 'waypoint_manager_node:peer_timeout:=1.0'), {},
        {topics.ACTIVE_WAYPOINT: PointStamped, topics.MISSION_STATUS: DiagnosticArray})
    state = {topics.POSE: PoseStamped, topics.TWIST: TwistStamped}

    def tick(plant: TopicDriver, k: int) -> None:
        plant.publish(topics.POSE, pose(k * TICK_NS, (5.0, 5.0, 3.0)))   # far from every w
        plant.publish(topics.TWIST, twist(k * TICK_NS))
    plant = TopicDriver(ros_env, state, {}, name='plant')
    try:
        assert not plant.wait_matched(START_TIMEOUT_S), logs(manager)
        tick(plant, 0)
        assert status_message(reply(manager, driver, topics.MISSION_STATUS, 0)) == \
            'pursuing w1 of 5'
    finally:
        plant.close()
    plant = restarted_plant(ros_env, state, lambda p: tick(p, 1))
    try:
        status = driver.wait_for(topics.MISSION_STATUS, TICK_NS, CATCH_UP_TIMEOUT_S)
        assert status is not None, logs(manager)
        assert_logged(manager, 'not judging the tick: no /quad/pose, /quad/twist stamped '
                               '0.10 s (is quad_sim_node running?)')
        assert status_message(status) == 'pursuing w1 of 5'
    finally:
        plant.close()
