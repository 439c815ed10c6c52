"""
The simulator alone, fed wrenches by the test: bad ones are rejected.

(the last valid wrench stands in), a stamp going backwards is dropped, and a wrench stream that
stops is named after ``peer_timeout`` and given up on after ``peer_grace_period`` (exit 3).
"""

from __future__ import annotations

import math
import time

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import pytest
from quad_common import topics
from quad_common.ros_conversions import ros_time
from quad_common.shared_params import ATTITUDE_RATE
from std_msgs.msg import Header
from support.processes import LoggedProcess, logs
from support.topic_driver import TopicDriver

STEP_NS = round(1e9 / ATTITUDE_RATE.default)  # /quad/odometry: the paper config's attitude_rate
START_TIMEOUT_S = 60.0   # process start + discovery: a few s idle; generous for 2 busy cores
REPLY_TIMEOUT_S = 10.0   # one state through the simulator
GRACE_S = 10.0   # wall s: longer than start-up and discovery on a loaded 2-core machine


def wrench(t: int, thrust: float, frame: str = topics.BODY_FRAME) -> WrenchStamped:
    msg = WrenchStamped(header=Header(stamp=ros_time(t), frame_id=frame))
    msg.wrench.force.z = thrust
    return msg


@pytest.fixture
def sim(ros_env, ros_executable, repo_root):
    driver = TopicDriver(ros_env, {topics.WRENCH_COMMAND: WrenchStamped},
                         {topics.ODOMETRY: Odometry})
    process = LoggedProcess('quad_sim_node', [
        ros_executable('quad_sim', 'quad_sim_node'), '--ros-args',
        '--params-file', repo_root / 'config/paper_mission.yaml',
        '-p', 'quad_sim_node:wait_for_nodes:=[test_driver]',
        '-p', 'quad_sim_node:stop_on_mission_complete:=false',
        '-p', 'quad_sim_node:peer_timeout:=1.0',
        '-p', f'quad_sim_node:peer_grace_period:={GRACE_S}'], ros_env)
    try:
        assert not driver.wait_matched(START_TIMEOUT_S), logs(process)
        yield process, driver
    finally:
        driver.close()
        if process.interrupt(10) is None:
            process.kill()


def test_bad_wrenches_are_rejected_and_a_stopped_stream_is_given_up_on(sim):
    process, driver = sim

    def step(t: int, msg: WrenchStamped) -> Odometry | None:
        driver.publish(topics.WRENCH_COMMAND, msg)
        return driver.wait_for(topics.ODOMETRY, t + STEP_NS, REPLY_TIMEOUT_S)

    assert driver.wait_for(topics.ODOMETRY, 0, START_TIMEOUT_S) is not None, logs(process)
    assert step(0, wrench(0, 12.0)) is not None, logs(process)          # valid
    after_nan = step(STEP_NS, wrench(STEP_NS, math.nan))                 # the 12 N stands in
    assert after_nan is not None, logs(process)
    assert process.wait_for_line(f'rejected /attitude/wrench_command: non-finite values '
                                 f'[nan, 0.0, 0.0, 0.0] stamped {STEP_NS / 1e9:.3f} s: '
                                 f'keeping the last valid', REPLY_TIMEOUT_S), logs(process)
    state = after_nan.pose.pose
    assert all(math.isfinite(v) for v in (state.position.z, state.orientation.w))
    # Warnings are throttled to one a second per topic: this one is counted, not printed yet.
    assert step(2 * STEP_NS, wrench(2 * STEP_NS, 12.0, frame='world')) is not None
    assert process.wait_for_line('no /attitude/wrench_command (is attitude_pd_node running?) '
                                 f'stamped {3 * STEP_NS / 1e9:.3f} s',
                                 REPLY_TIMEOUT_S), logs(process)  # >= 1 s on
    driver.publish(topics.WRENCH_COMMAND, wrench(0, 12.0))                 # backwards: dropped
    assert process.wait_for_line(f'rejected /attitude/wrench_command: stamp 0.000 s goes '
                                 f'backwards (last {2 * STEP_NS / 1e9:.3f} s): dropped (1 more '
                                 f'rejected since the last warning)',
                                 REPLY_TIMEOUT_S), logs(process)
    last_sent = time.monotonic()   # before the last wrench: the sim's wait starts after it
    assert step(3 * STEP_NS, wrench(3 * STEP_NS, 12.0)) is not None, logs(process)
    assert driver.stamps(topics.ODOMETRY) == [k * STEP_NS for k in range(5)]  # no extra step

    # No more wrenches: named after peer_timeout, given up on after the grace period.
    assert process.wait_for_line('no /attitude/wrench_command (is attitude_pd_node running?) '
                                 f'stamped {4 * STEP_NS / 1e9:.3f} s',
                                 REPLY_TIMEOUT_S), logs(process)
    assert process.wait(GRACE_S + 15.0) == 3, logs(process)
    assert time.monotonic() - last_sent > GRACE_S, logs(process)
    assert f'giving up after {GRACE_S:g} s of wall time' in process.log
