"""
A plant written as an outsider would write it drives the waypoint manager and the guidance.

The plant here shares no code with ``quad_sim`` or the nodes: it builds its own messages and
publishes with rclpy's default QoS (``create_publisher(Type, topic, 10)``: reliable, volatile,
depth 10), as most drivers, bridges and ``ros2 topic pub`` do. It is the ideal design model
of the paper, the double integrator of eq. 6 with no disturbance, x_{k+1} = A x_k + B u_k
(eqs. 8-9, T = 0.1 s), publishing ``/clock``, ``/quad/pose`` and ``/quad/twist`` at the
guidance ticks only. In lockstep it waits for the setpoints of each tick before it steps, and
it checks every u_k the guidance publishes against eq. 23 computed here, and every active
waypoint against eq. 19 computed here. The nodes take ``config/external_plant.yaml`` over the
mission's file, as the README tells a user to.

A BEST_EFFORT state source (as PX4's DDS bridge publishes its odometry) flies the mission in
real-time mode once the subscriptions are told so by ``qos_overrides`` parameters.
"""

from __future__ import annotations

import os
from pathlib import Path
import re
import threading
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import (PointStamped, PoseStamped, QuaternionStamped, TwistStamped,
                               Vector3Stamped)
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
from support.processes import LoggedProcess, logs
from support.topic_driver import TopicDriver
import yaml

PLANT_NAME = 'external_plant'
T = 0.1                    # s, sampling time (Table 2)
TICK_NS = 100_000_000      # T in ns
WAYPOINTS = np.array([[0, 0, 3], [3, 0, 3], [3, 3, 3], [6, 3, 3], [6, 3, 0]], float)  # 4.2
LAMBDA = 0.5               # m, detection radius (Table 2)
TAU = 60.0                 # samples of T, time of convergence (Table 2, read as samples)
MASS = 1.0                 # kg (Table 1)
F_MIN = np.array([-0.2, -0.2, -0.15])  # N, disturbance bounds (Table 2)
F_MAX = np.array([0.2, 0.2, 0.15])
MAX_TICKS = 600            # 60 s of sim time: the mission takes about 33 s
START_TIMEOUT_S = 30.0     # process start and discovery on a loaded 2-core machine
REPLY_TIMEOUT_S = 10.0     # one tick through two processes
GUIDANCE_REPLY = ('/guidance/control_input', '/guidance/thrust_setpoint',
                  '/guidance/attitude_setpoint')
WAYPOINT_REPLY = ('/waypoints/active', '/mission/status')
# eq. 23 here and in the guidance are the same float64 operations in a different order on
# values of order 1-10 (m, m/s): the results agree to a few ulp, far inside 1e-9 m/s^2.
U_TOLERANCE = 1e-9

# Eqs. 8, 9, 12 and 17 written out for T = 0.1 s.
I3 = np.eye(3)
A = np.block([[I3, T * I3], [np.zeros((3, 3)), I3]])
B = np.vstack([T ** 2 / 2 * I3, T * I3])
SIGMA = np.vstack([I3, I3])
D_MIN = SIGMA.T @ B @ F_MIN / MASS     # eq. 15
D_MAX = SIGMA.T @ B @ F_MAX / MASS     # eq. 16
D_0 = (D_MAX + D_MIN) / 2              # eq. 17: 0 for the symmetric bounds of Table 2


def expected_u(k: int, x: np.ndarray, w: np.ndarray, k_start: int, s_0: np.ndarray):
    """u_k of eq. 23 with s_bar_{k+1} of eq. 21 (reaching phase from tick k_start, s_0)."""
    remaining = TAU + k_start - (k + 1)
    s_bar_next = remaining / TAU * s_0 if remaining > 0 else np.zeros(3)
    x_ref = np.concatenate([w, np.zeros(3)])      # x_bar (eq. 12), constant in a phase
    rhs = s_bar_next - SIGMA.T @ A @ x + SIGMA.T @ x_ref - D_0
    return np.linalg.solve(SIGMA.T @ B, rhs)


def _stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class DoubleIntegratorPlant:
    """An rclpy node of its own (own context, the test's domain), default QoS everywhere."""

    def __init__(self, env: dict, state_qos: QoSProfile | int = 10) -> None:
        self.context = Context()
        saved = os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = env['ROS_AUTOMATIC_DISCOVERY_RANGE']
        try:
            rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']))
            self.node = rclpy.create_node(PLANT_NAME, context=self.context)
        finally:
            if saved is None:
                del os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']
            else:
                os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = saved
        node = self.node
        self.clock_pub = node.create_publisher(Clock, '/clock', state_qos)
        self.pose_pub = node.create_publisher(PoseStamped, '/quad/pose', state_qos)
        self.twist_pub = node.create_publisher(TwistStamped, '/quad/twist', state_qos)
        self.inbox: dict[str, dict[int, object]] = {}
        self.changed = threading.Condition()
        self.subs = {topic: self._collect(cls, topic) for cls, topic in (
            (Vector3Stamped, GUIDANCE_REPLY[0]),
            (Vector3Stamped, GUIDANCE_REPLY[1]),
            (QuaternionStamped, GUIDANCE_REPLY[2]),
            (PointStamped, WAYPOINT_REPLY[0]),
            (DiagnosticArray, WAYPOINT_REPLY[1]))}
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(node)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _collect(self, cls: type, topic: str):
        self.inbox[topic] = {}

        def store(msg) -> None:
            with self.changed:
                t = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                self.inbox[topic][t] = msg
                self.changed.notify_all()
        return self.node.create_subscription(cls, topic, store, 10)

    def _spin(self) -> None:
        while not self._stop and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def wait_matched(self, subscribers: int, inputs: tuple[str, ...], timeout: float) -> bool:
        """
        Each state publisher has ``subscribers`` matched.

        The subscriptions of ``inputs`` a publisher each.
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if (all(p.get_subscription_count() >= subscribers
                    for p in (self.clock_pub, self.pose_pub, self.twist_pub))
                    and all(self.subs[topic].get_publisher_count() >= 1 for topic in inputs)):
                return True
            time.sleep(0.02)
        return False

    def publish_state(self, t: int, x: np.ndarray) -> None:
        self.clock_pub.publish(Clock(clock=_stamp(t)))
        header = Header(stamp=_stamp(t), frame_id='world')
        pose = PoseStamped(header=header)
        position = pose.pose.position
        position.x, position.y, position.z = (float(v) for v in x[:3])
        pose.pose.orientation.w = 1.0
        self.pose_pub.publish(pose)
        twist = TwistStamped(header=header)
        velocity = twist.twist.linear
        velocity.x, velocity.y, velocity.z = (float(v) for v in x[3:])
        self.twist_pub.publish(twist)

    def latest(self, topic: str, t: int):
        """Return the newest message on ``topic`` stamped ``t`` or earlier, or None."""
        with self.changed:
            stamps = [s for s in self.inbox[topic] if s <= t]
            return self.inbox[topic][max(stamps)] if stamps else None

    def wait_for(self, topics: tuple[str, ...], t: int, timeout: float) -> dict | None:
        """
        Return the messages stamped ``t`` on every topic of ``topics``.

        (None after ``timeout``).
        """
        deadline = time.monotonic() + timeout
        with self.changed:
            while not all(t in self.inbox[topic] for topic in topics):
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self.changed.wait(left)
            return {topic: self.inbox[topic][t] for topic in topics}

    def missing(self, t: int) -> list[str]:
        """Return the reply topics without a message stamped ``t``."""
        with self.changed:
            return [topic for topic in self.inbox if t not in self.inbox[topic]]

    def close(self) -> None:
        self._stop = True
        self._thread.join(timeout=5)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def nodes_under_test(ros_env, ros_executable, repo_root):
    """``start(*nodes)``: the waypoint manager and/or the guidance with the paper config."""
    started: list[LoggedProcess] = []

    def start(*names: str, plant_file: Path | None = None) -> list[LoggedProcess]:
        packages = {'waypoint_manager_node': 'waypoint_manager',
                    'smc_guidance_node': 'smc_guidance'}
        for name in names:   # external_plant.yaml names this plant the consumer of their replies
            started.append(LoggedProcess(name, [
                ros_executable(packages[name], name), '--ros-args',
                '--params-file', repo_root / 'config/paper_mission.yaml',
                '--params-file', plant_file or repo_root / 'config/external_plant.yaml'],
                ros_env))
        return started
    yield start
    for process in started:
        if process.interrupt(10) is None:
            process.kill()


def xyz(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def test_independent_double_integrator_flies_the_paper_mission_in_lockstep(
        ros_env, nodes_under_test):
    processes = nodes_under_test('waypoint_manager_node', 'smc_guidance_node')
    plant = DoubleIntegratorPlant(ros_env)
    try:
        # Consumers matched before step 0: both nodes take the state and the clock.
        assert plant.wait_matched(2, GUIDANCE_REPLY + WAYPOINT_REPLY, START_TIMEOUT_S), \
            f'not matched\n{logs(*processes)}'
        x = np.zeros(6)               # at rest at point O (Section 4.2)
        j, k_start, s_0 = 0, 0, None  # active waypoint index; its reaching phase (eq. 21)
        detections: list[int] = []    # k_j
        complete_at = None
        for k in range(MAX_TICKS):
            t = k * TICK_NS
            plant.publish_state(t, x)
            got = plant.wait_for(GUIDANCE_REPLY + WAYPOINT_REPLY, t, REPLY_TIMEOUT_S)
            assert got is not None, (f'no reply for tick {k} on {plant.missing(t)}\n'
                                     f'{logs(*processes)}')
            # eq. 19: w_j is detected once y_k is in its closed ball of radius lambda; the
            # next one is active from this tick on, and its reaching phase starts here with
            # s_0 = s_k relative to it; the last one stays active (hover).
            if len(detections) < len(WAYPOINTS) and (
                    np.linalg.norm(x[:3] - WAYPOINTS[j]) <= LAMBDA):
                detections.append(k)
                if j < len(WAYPOINTS) - 1:
                    j, s_0 = j + 1, None
            if s_0 is None:
                k_start, s_0 = k, SIGMA.T @ (x - np.concatenate([WAYPOINTS[j], np.zeros(3)]))
            np.testing.assert_array_equal(xyz(got['/waypoints/active'].point), WAYPOINTS[j],
                                          err_msg=f'tick {k}')
            u = xyz(got['/guidance/control_input'].vector)
            np.testing.assert_allclose(u, expected_u(k, x, WAYPOINTS[j], k_start, s_0),
                                       rtol=0, atol=U_TOLERANCE, err_msg=f'tick {k}')
            values = {kv.key: kv.value for kv in got['/mission/status'].status[0].values}
            assert values['detected'] == str(len(detections)), f'tick {k}'
            if values['complete'] == 'true':
                complete_at = k
                break
            x = A @ x + B @ u         # eq. 6 with f_k = 0 (Assumption 1, no wind)
        assert len(detections) == len(WAYPOINTS), (detections, logs(*processes))
        assert complete_at is not None, logs(*processes)
    finally:
        plant.close()


def test_single_volatile_state_published_once_reaches_the_waypoint_manager(
        ros_env, nodes_under_test):
    (manager,) = nodes_under_test('waypoint_manager_node')
    plant = DoubleIntegratorPlant(ros_env)
    try:
        assert plant.wait_matched(1, WAYPOINT_REPLY, START_TIMEOUT_S), \
            f'not matched\n{logs(manager)}'
        t = 5 * TICK_NS                      # a tick: 0.5 s
        # 0.2 m below w1 = [0, 0, 3], inside its sphere (lambda = 0.5 m): w1 is detected and
        # w2 = [3, 0, 3] becomes active at this very tick.
        plant.publish_state(t, np.array([0.0, 0.0, 2.8, 0.0, 0.0, 0.0]))
        got = plant.wait_for(WAYPOINT_REPLY, t, REPLY_TIMEOUT_S)
        assert got is not None, f'no active waypoint / status stamped 0.5 s\n{logs(manager)}'
        np.testing.assert_array_equal(xyz(got['/waypoints/active'].point), WAYPOINTS[1])
        values = {kv.key: kv.value for kv in got['/mission/status'].status[0].values}
        assert (values['active_waypoint'], values['detected']) == ('2', '1'), values
    finally:
        plant.close()


def test_waypoint_manager_answers_its_first_tick_only_once_its_status_consumers_hear_it(
        ros_env, nodes_under_test):
    """
    Check that a volatile subscription gets only what is sent after it matched.

    The first tick waits for the nodes of status_consumers (here the plant), so one that comes late
    still gets it.
    """
    (manager,) = nodes_under_test('waypoint_manager_node')
    source = TopicDriver(ros_env, {'/quad/pose': PoseStamped, '/quad/twist': TwistStamped},
                         {}, name='state_source')
    plant = None
    try:
        assert not source.wait_matched(START_TIMEOUT_S), logs(manager)
        source.publish('/quad/pose', PoseStamped(header=Header(stamp=_stamp(0),
                                                               frame_id='world')))
        source.publish('/quad/twist', TwistStamped(header=Header(stamp=_stamp(0),
                                                                 frame_id='world')))
        assert manager.wait_for_line(f"waiting for ['{PLANT_NAME}'] to subscribe to "
                                     f"/waypoints/active and /mission/status before the first "
                                     f"tick", REPLY_TIMEOUT_S), logs(manager)
        plant = DoubleIntegratorPlant(ros_env)    # volatile subscriptions, created only now
        got = plant.wait_for(WAYPOINT_REPLY, 0, REPLY_TIMEOUT_S)
        assert got is not None, f'no reply for tick 0 on {plant.missing(0)}\n{logs(manager)}'
        np.testing.assert_array_equal(xyz(got['/waypoints/active'].point), WAYPOINTS[0])
    finally:
        source.close()
        if plant is not None:
            plant.close()


BEST_EFFORT_STATE = """    qos_overrides:
      /quad/pose:
        publisher: {reliability: best_effort}
        subscription: {reliability: best_effort}
      /quad/twist:
        publisher: {reliability: best_effort}
        subscription: {reliability: best_effort}
"""
"""For the shared section of the mission file: quad_sim_node publishes the state BEST_EFFORT,
every subscriber (waypoint manager, guidance, PD, recorder) is told to accept it."""


def test_best_effort_state_source_flies_the_mission_in_real_time(repo_root, ros_env,
                                                                 tmp_path):
    text = (repo_root / 'config/paper_mission.yaml').read_text()
    shared_end = re.search(r'^    lockstep: .*\n', text, re.MULTILINE).end()
    config = tmp_path / 'best_effort_state.yaml'
    config.write_text(text[:shared_end] + BEST_EFFORT_STATE + text[shared_end:])
    out = tmp_path / 'run'
    # x1: wall-clock pace, where the setpoint latency stays inside the law's margin (README,
    # "Real-time mode and latency"); a 33 s mission plus start-up.
    mission = LoggedProcess('run_mission.sh', [
        repo_root / 'scripts/run_mission.sh', '--config', config, '--seed', '0',
        '--out', out, '--realtime', '1'], ros_env)
    try:
        status = mission.wait(300)
    finally:
        mission.kill()
    assert status == 0 and 'mission COMPLETED' in mission.log, logs(mission)
    metadata = yaml.safe_load((out / 'bag/metadata.yaml').read_text())
    offered = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
               for t in metadata['rosbag2_bagfile_information']['topics_with_message_count']}
    for topic in ('/quad/pose', '/quad/twist'):   # the source really was best effort
        assert [p['reliability'] for p in offered[topic]] == ['best_effort'], offered[topic]
    assert [p['reliability'] for p in offered['/quad/wind']] == ['reliable']


@pytest.mark.parametrize('override, reason', [
    ('reliability:=sometimes', 'Unexpected QoS override for policy `reliability`'),
    ('depth:=ten', "expecting type 'INTEGER'")])
def test_bad_qos_override_is_one_line(ros_env, ros_executable, override, reason):
    node = LoggedProcess('waypoint_manager_node', [
        ros_executable('waypoint_manager', 'waypoint_manager_node'), '--ros-args',
        '-p', f'qos_overrides./quad/pose.subscription.{override}'], ros_env)
    status = node.wait(30)
    node.kill()
    assert status == 2, logs(node)
    (line,) = [line for line in node.lines if 'error' in line]
    assert line.startswith('waypoint_manager_node: error: qos_overrides./quad/pose.subscription')
    assert reason in line and 'Traceback' not in node.log, logs(node)


def test_best_effort_plant_in_real_time_completes_the_mission(ros_env, nodes_under_test,
                                                              repo_root, tmp_path):
    """
    Check the independent plant publishing BEST_EFFORT at wall-clock pace.

    (one tick per 0.1 s of wall time, the latest u_k it holds applied), the nodes told so by the
    switch that external_plant.yaml documents.
    """
    text = (repo_root / 'config/external_plant.yaml').read_text()
    plant_file = tmp_path / 'best_effort_plant.yaml'
    assert text.count('reliability: reliable') == 2     # pose and twist subscriptions
    plant_file.write_text(text.replace('reliability: reliable', 'reliability: best_effort'))
    processes = nodes_under_test('waypoint_manager_node', 'smc_guidance_node',
                                 plant_file=plant_file)
    plant = DoubleIntegratorPlant(ros_env, QoSProfile(
        depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    try:
        assert plant.wait_matched(2, GUIDANCE_REPLY + WAYPOINT_REPLY, START_TIMEOUT_S), \
            f'not matched\n{logs(*processes)}'
        x, u = np.zeros(6), np.zeros(3)
        late, complete = 0, False
        started = time.monotonic()
        for k in range(MAX_TICKS):
            plant.publish_state(k * TICK_NS, x)
            time.sleep(max(0.0, started + (k + 1) * T - time.monotonic()))
            reply = plant.latest('/guidance/control_input', k * TICK_NS)
            if reply is not None:
                u = xyz(reply.vector)
            late += reply is None or reply.header.stamp.sec * 10**9 \
                + reply.header.stamp.nanosec != k * TICK_NS
            status = plant.latest('/mission/status', k * TICK_NS)
            if status is not None and {kv.key: kv.value for kv in status.status[0].values}[
                    'complete'] == 'true':
                complete = True
                break
            x = A @ x + B @ u         # eq. 6, the latest u_k held
        print(f'best-effort plant: {k + 1} ticks, {late} without their own u_k in time')
        assert complete, f'{late} ticks late\n{logs(*processes)}'
    finally:
        plant.close()
