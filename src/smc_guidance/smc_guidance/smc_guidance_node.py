"""
``smc_guidance_node``: the SMC guidance law (eqs. 12-23, Section 3.5) at every tick.

At a guidance tick t it waits for ``/quad/pose``, ``/quad/twist`` and ``/waypoints/active``
all stamped t, then publishes the attitude and thrust setpoints, s_k and u_k, stamped t.
With ``controller: pid`` the cascaded PID baseline (``cascaded_pid.py``) computes them
instead, through the same topics (s_k = (r - w_j) + v for comparison, u_k = its a_sp).

Faults: an input with NaN/inf, a frame other than ``world`` or a stamp going backwards is
rejected with a throttled warning (the last valid input stands in for bad content); when the
state stops for ``peer_timeout`` wall seconds the node says it is not publishing (it publishes
only on a complete tick). Started mid-mission (a restart), it begins a fresh reaching phase
from where the vehicle is, and says so.
"""

from __future__ import annotations

import sys
import time

from geometry_msgs.msg import (
    PointStamped, PoseStamped, QuaternionStamped, TwistStamped, Vector3Stamped)
import numpy as np
from quad_common import topics
from quad_common.input_gate import InputGate
from quad_common.params import seconds_to_ns
from quad_common.ros_conversions import quaternion, ros_time, vector3, xyz
from quad_common.ros_main import GraphNode, run_node
from quad_common.ros_params import ParameterBinding
from quad_common.ros_qos import STREAM_QOS
from quad_common.shared_params import RUN_SHAPE
from quad_common.stamp_sync import StampedInputs
from rclpy.context import Context
from smc_guidance.guidance_factory import GUIDANCE_NODE_PARAMS, GuidanceSetup, make_guidance
from smc_guidance.guidance_law import GuidanceCommand, SmcGuidance
from std_msgs.msg import Header

NODE_NAME = 'smc_guidance_node'


class SmcGuidanceNode(GraphNode):
    """Thin ROS shell around :class:`SmcGuidance` (or, ``controller: pid``, ``CascadedPid``)."""

    def __init__(self, context: Context | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.params = ParameterBinding(
            self, GUIDANCE_NODE_PARAMS, lambda v: GuidanceSetup.from_params(v, NODE_NAME),
            on_change=self.on_new_parameters, fixed=RUN_SHAPE)
        self.guidance = make_guidance(self.params.config)
        self.period_ns = seconds_to_ns(self.params.config.sampling_time)
        self.inputs = StampedInputs(('pose', 'twist', 'waypoint'))
        self.gates = {name: InputGate(topic, topics.WORLD_FRAME) for name, topic in (
            ('pose', topics.POSE), ('twist', topics.TWIST), ('waypoint', topics.ACTIVE_WAYPOINT))}
        self.last_tick_ns = -1
        self.last_tick_wall = 0.0
        self.attitude_pub = self.publisher(QuaternionStamped, topics.ATTITUDE_SETPOINT,
                                           STREAM_QOS)
        self.thrust_pub = self.publisher(Vector3Stamped, topics.THRUST_SETPOINT, STREAM_QOS)
        self.surface_pub = self.publisher(Vector3Stamped, topics.SLIDING_SURFACE, STREAM_QOS)
        self.input_pub = self.publisher(Vector3Stamped, topics.CONTROL_INPUT, STREAM_QOS)
        self.subscribe_at_ticks(PoseStamped, topics.POSE, self.on_pose)
        self.subscribe_at_ticks(TwistStamped, topics.TWIST, self.on_twist)
        self.subscribe_at_ticks(PointStamped, topics.ACTIVE_WAYPOINT, self.on_waypoint)
        self.report_silent_peers(lambda: self.params.config.peer_timeout, self.awaited)
        self.serve_until_heard(self.serve, 0.05)
        self.log_controller()

    def log_controller(self) -> None:
        setup = self.params.config
        if isinstance(self.guidance, SmcGuidance):
            bounds = self.guidance.bounds
            self.get_logger().info(f'controller smc, T = {setup.sampling_time:g} s, delta_d = '
                                   f'{np.round(bounds.delta_d, 6).tolist()} m, d_0 = '
                                   f'{np.round(bounds.d_0, 6).tolist()} m')
        else:
            pid = setup.pid
            self.get_logger().info(
                f'controller pid, T = {setup.sampling_time:g} s, K_p = '
                f'{pid.position_gain.tolist()} 1/s, K_v = {pid.velocity_gain.tolist()} 1/s, '
                f'K_i = {pid.integral_gain.tolist()} 1/s^2, K_d = '
                f'{pid.derivative_gain.tolist()}, speed limits xy/up/down = '
                f'{pid.max_horizontal_speed:g}/{pid.max_climb_rate:g}/'
                f'{pid.max_descent_rate:g} m/s')

    def on_new_parameters(self, setup: GuidanceSetup) -> None:
        self.guidance = make_guidance(setup)
        self.get_logger().info('new parameters: a fresh reaching phase (PID: a zero integrator) '
                               'starts at the next tick')
        self.log_controller()

    def on_pose(self, t: int, msg: PoseStamped) -> None:
        self.store('pose', t, msg.header.frame_id, xyz(msg.pose.position))

    def on_twist(self, t: int, msg: TwistStamped) -> None:
        self.store('twist', t, msg.header.frame_id, xyz(msg.twist.linear))

    def on_waypoint(self, t: int, msg: PointStamped) -> None:
        self.store('waypoint', t, msg.header.frame_id, xyz(msg.point))

    def store(self, name: str, t: int, frame_id: str, value: np.ndarray) -> None:
        """
        Keep a tick's valid input; compute the tick once pose, twist and waypoint are in.

        A tick already served is older than, or a repeat of, what each gate admitted last:
        the gate drops it (a repeat silently, an older stamp with a warning).
        """
        value = self.admit(self.gates[name], t, frame_id, value)
        if value is None:
            return
        self.inputs.put(name, t, value)
        self.serve()

    def serve(self) -> None:
        """
        Compute the newest complete tick, once the setpoints' consumers hear us.

        Until every node of ``setpoint_consumers`` has a matched subscription on both
        setpoint topics, complete ticks wait (a timer retries); then only the newest is
        computed, so a restarted guidance starts its reaching phase when its commands are
        applied, not seconds before (in lockstep only one tick is ever pending).
        """
        complete = [t for t in self.inputs.stamps('pose') if self.inputs.complete(t)]
        if not complete or not self.audience_heard(
                self.params.config.setpoint_consumers, (self.attitude_pub, self.thrust_pub),
                'the setpoints'):
            return
        t = complete[-1]
        if self.last_tick_ns < 0 and t > 0:
            self.get_logger().warn(f'started mid-mission at t = {t / 1e9:.2f} s: a fresh '
                                   f'reaching phase from where the vehicle is')
        self.last_tick_ns = t
        self.last_tick_wall = time.monotonic()
        command = self.guidance.update(t // self.period_ns, self.inputs.get('pose', t),
                                       self.inputs.get('twist', t),
                                       self.inputs.get('waypoint', t))
        self.inputs.drop_through(t)
        self.publish(t, command)

    def awaited(self) -> tuple[float, str] | None:
        """Once flying: what the next tick lacks, since the last tick (report_silent_peers)."""
        if self.last_tick_ns < 0:
            return None
        t = self.last_tick_ns + self.period_ns
        missing = [self.gates[name].topic for name in ('pose', 'twist', 'waypoint')
                   if not self.inputs.has(name, t)]
        if not missing:
            return None
        return self.last_tick_wall, (f"not publishing setpoints: no {', '.join(missing)} "
                                     f'stamped {t / 1e9:.2f} s')

    def publish(self, t: int, c: GuidanceCommand) -> None:
        world = Header(stamp=ros_time(t), frame_id=topics.WORLD_FRAME)
        body = Header(stamp=world.stamp, frame_id=topics.BODY_FRAME)
        # s_k and u_k first, the setpoints the PD waits for last: a guidance killed between two
        # of these publishes then leaves the tick unserved in lockstep, and its restart serves
        # it whole. With the setpoints first, a kill after them let the loop go on without
        # that tick's s_k and u_k in the bag (seen once in a restart test: run_mission.sh
        # exit 1, 'bag NOT whole'). The setpoints wait two publishes longer (microseconds).
        self.surface_pub.publish(Vector3Stamped(header=world, vector=vector3(c.sliding_surface)))
        self.input_pub.publish(Vector3Stamped(header=world, vector=vector3(c.control_input)))
        self.thrust_pub.publish(Vector3Stamped(header=body,
                                               vector=vector3([0.0, 0.0, c.thrust])))
        self.attitude_pub.publish(QuaternionStamped(header=world,
                                                    quaternion=quaternion(c.attitude)))
        if c.new_phase is not None and not c.new_phase.condition_22:  # the PID: no (22)
            self.get_logger().info(
                f'pursuing {c.new_phase.waypoint.tolist()} from k = {c.k}, '
                f's = {np.round(c.new_phase.s_0, 4).tolist()} m')
        elif c.new_phase is not None:
            verdicts = ', '.join(v.value for v in c.new_phase.condition_22)
            self.get_logger().info(
                f'reaching phase towards {c.new_phase.waypoint.tolist()} from k = {c.k}, '
                f's_0 = {np.round(c.new_phase.s_0, 4).tolist()} m; condition (22): {verdicts}')
        if c.limits.any_active:
            self.get_logger().warn(
                f'command limited at t = {t / 1e9:.2f} s (u bound {c.limits.control_input}, '
                f'tilt {c.limits.tilt}, thrust {c.limits.thrust})',
                throttle_duration_sec=1.0)


def main(argv: list[str] | None = None) -> int:
    return run_node(NODE_NAME, SmcGuidanceNode, argv)


if __name__ == '__main__':
    sys.exit(main())
