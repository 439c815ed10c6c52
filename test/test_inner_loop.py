"""
``inner_loop`` (mission_runner): the simulator and the attitude PD composed in one process.

A test driver in a process of its own stands in for the guidance: it feeds the setpoints
and, with default QoS, collects what an outside subscriber gets of the inner loop's two
streams. Both nodes must still be nodes of their own names, and every state must get its
wrench, computed from the setpoints the driver gave. A bad parameter of any node of a
composition (``inner_loop``, or ``flight_stack`` with the waypoint manager and the guidance
too) is one line and exit 2.
"""

from __future__ import annotations

from geometry_msgs.msg import QuaternionStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
import pytest
from quad_common import topics
from quad_common.ros_conversions import ros_time
from quad_common.shared_params import ATTITUDE_RATE, SAMPLING_TIME
from support.processes import LoggedProcess, logs
from support.topic_driver import TopicDriver
from support.waiting import wait_until

START_TIMEOUT_S = 60.0   # process start and discovery: a few s idle; generous for 2 busy cores
# Node names reach a participant by a discovery path of their own, which can lag behind the
# endpoints' matching on a loaded machine (seen: only {'test_driver'} listed right after the
# match): the names are waited for, bounded as the start is.
NAMES_TIMEOUT_S = START_TIMEOUT_S
REPLY_TIMEOUT_S = 30.0   # a tick through the composition: ms idle; generous for 2 busy cores
# The composition has exited: what it sent is in the driver's queues or lost; the bound is
# for the driver's spin thread to take it, on a machine whose cores are busy.
DELIVERY_TIMEOUT_S = 30.0
STEP_NS = round(1e9 / ATTITUDE_RATE.default)   # the paper config's attitude step
TICK_NS = round(SAMPLING_TIME.default * 1e9)   # T
THRUST = 12.0         # N: 2.19 N above the weight m g = 9.81 N (Table 1), so the vehicle climbs
DURATION_TICKS = 3    # max_duration 0.3 s: the simulator then stops (exit 1, not complete)


def setpoints(t: int) -> tuple[QuaternionStamped, Vector3Stamped]:
    attitude = QuaternionStamped()
    attitude.header.stamp, attitude.header.frame_id = ros_time(t), topics.WORLD_FRAME
    attitude.quaternion.w = 1.0          # level, heading 0: the vehicle's own attitude
    thrust = Vector3Stamped()
    thrust.header.stamp, thrust.header.frame_id = ros_time(t), topics.BODY_FRAME
    thrust.vector.z = THRUST
    return attitude, thrust


def start_composition(ros_env, ros_executable, repo_root, *params: str,
                      executable: str = 'inner_loop') -> LoggedProcess:
    """
    Run ``executable`` of mission_runner with the paper mission's parameters plus ``params``.

    (``node:name:=value``).
    """
    return LoggedProcess(executable, [
        ros_executable('mission_runner', executable), '--ros-args', '--params-file',
        repo_root / 'config/paper_mission.yaml', *[a for p in params for a in ('-p', p)]],
        ros_env)


def test_an_outside_guidance_flies_the_composed_inner_loop_in_lockstep(
        ros_env, ros_executable, repo_root):
    process = start_composition(
        ros_env, ros_executable, repo_root,
        'quad_sim_node:wait_for_nodes:=[attitude_pd_node, test_driver]',
        'quad_sim_node:stop_on_mission_complete:=false',
        f'quad_sim_node:max_duration:={DURATION_TICKS * TICK_NS / 1e9}')
    driver = TopicDriver(ros_env, {topics.ATTITUDE_SETPOINT: QuaternionStamped,
                                   topics.THRUST_SETPOINT: Vector3Stamped},
                         {topics.ODOMETRY: Odometry, topics.WRENCH_COMMAND: WrenchStamped})
    try:
        assert not driver.wait_matched(START_TIMEOUT_S), logs(process)
        composed = {'quad_sim_node', 'attitude_pd_node'}
        names = wait_until(lambda: set(driver.node.get_node_names()), composed.issubset,
                           NAMES_TIMEOUT_S)
        assert composed <= names, names
        for k in range(DURATION_TICKS + 1):   # lockstep: the PD waits for each tick's pair
            attitude, thrust = setpoints(k * TICK_NS)
            driver.publish(topics.ATTITUDE_SETPOINT, attitude)
            driver.publish(topics.THRUST_SETPOINT, thrust)
            # Paced by the replies, as a guidance is: a pair sent before the PD has matched
            # the driver's publishers reaches it only from their history, which its catch-up
            # takes the latest of; the tick's first wrench says the pair arrived.
            assert driver.wait_for(topics.WRENCH_COMMAND, k * TICK_NS, REPLY_TIMEOUT_S), \
                logs(process)
        status = process.wait(START_TIMEOUT_S)
        assert status == 1, logs(process)   # max_duration reached: "not complete", as asked
        assert 'mission not complete after 0.3 s of sim time' in process.log, logs(process)
        steps = DURATION_TICKS * TICK_NS // STEP_NS + 1     # 0 .. 0.3 s every attitude step
        assert driver.wait_for_counts({topics.ODOMETRY: steps, topics.WRENCH_COMMAND: steps},
                                      DELIVERY_TIMEOUT_S), logs(process)
    finally:
        driver.close()
        if process.interrupt(10) is None:
            process.kill()
    expected = [k * STEP_NS for k in range(steps)]
    assert driver.stamps(topics.ODOMETRY) == expected
    assert driver.stamps(topics.WRENCH_COMMAND) == expected   # a wrench for every state
    for msg in driver.received[topics.WRENCH_COMMAND]:
        assert msg.header.frame_id == topics.BODY_FRAME
        assert msg.wrench.force.z == THRUST          # the PD passes the thrust setpoint on
        # Level setpoint, a level vehicle with no body rates: zero error, zero torque.
        assert (msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z) == (0, 0, 0)
    # Climbing at (T - m g) / m = 2.19 m/s^2 at most (the motors lag behind the command from
    # rest): z(0.3 s) <= 0.5 2.19 0.3^2 = 0.0986 m; with the lag of tau = 0.01 s (Table 1) the
    # vehicle loses about 2.19 tau 0.3 = 0.0066 m of it, so well above 0.05 m.
    z = driver.received[topics.ODOMETRY][-1].pose.pose.position.z
    assert 0.05 < z < 0.0986, z


@pytest.mark.parametrize('executable, param, names', [
    ('inner_loop', 'quad_sim_node:physics_rate:=-5.0', 'quad_sim_node.physics_rate'),
    ('inner_loop', 'attitude_pd_node:kp:=-1.0', 'attitude_pd_node.kp'),
    ('inner_loop', 'quad_sim_node:measurement_delay:=-1', 'quad_sim_node.measurement_delay'),
    ('flight_stack', 'waypoint_manager_node:detection_radius:=-1.0',
     'waypoint_manager_node.detection_radius'),
    ('flight_stack', 'smc_guidance_node:mass:=-1.0', 'smc_guidance_node.mass'),
    ('flight_stack', 'quad_sim_node:physics_rate:=-5.0', 'quad_sim_node.physics_rate')])
def test_a_bad_parameter_of_any_composed_node_is_one_line(ros_env, ros_executable, repo_root,
                                                          executable, param, names):
    process = start_composition(ros_env, ros_executable, repo_root, param,
                                executable=executable)
    status = process.wait(START_TIMEOUT_S)
    process.kill()
    assert status == 2, logs(process)
    (line,) = [line for line in process.lines if 'error' in line]
    assert line.startswith(f'{executable}: error: {names}: expected'), logs(process)
    assert 'Traceback' not in process.log
