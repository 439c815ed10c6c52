"""
``attitude_pd_node``: the saturated attitude PD (Section 4.1) at every attitude step.

For each state stamped t (``/quad/odometry``: its orientation and its body rates, the twist's
angular part in ``base_link``) it publishes
``/attitude/wrench_command`` stamped t: force.z = the thrust setpoint (N), torque from the
attitude error and body rates (N m), frame ``base_link``. At a guidance tick in lockstep it
waits for the setpoints stamped t; between ticks it holds the latest ones. In real-time
mode a state that comes before any setpoint gets no wrench (the simulator keeps its last).

Faults: an input with NaN/inf, an unexpected frame, a quaternion that is no rotation or a
stamp going backwards is rejected with a throttled warning (the last valid input stands in for
bad content). In real-time mode, setpoints older than ``setpoint_timeout`` (sim time) are
replaced by the failsafe hold: level attitude at the vehicle's heading, ``hover_thrust``; the
node says when it enters and leaves it. In lockstep it waits instead, naming the silent peer.

Real-time mode also measures how late each setpoint is first applied (``setpoint_latency.py``):
a throttled warning above ``setpoint_latency_warning``, a summary line when the node stops.
"""

from __future__ import annotations

from dataclasses import dataclass
import sys
import time

from geometry_msgs.msg import QuaternionStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from quad_common import topics
from quad_common.input_gate import InputGate
from quad_common.ros_conversions import (
    ANGULAR, ORIENTATION, read_flat, stamp_ns, wrench_bytes, xyzw)
from quad_common.ros_main import GraphNode, run_node
from quad_common.ros_params import ParameterBinding
from quad_common.ros_qos import STREAM_QOS
from quad_common.shared_params import RUN_SHAPE
from quad_common.stamp_sync import StampedInputs
from rclpy.context import Context
from smc_guidance.attitude_pd import (
    ATTITUDE_NODE_PARAMS, AttitudeNodeConfig, AttitudePD, level_attitude)
from smc_guidance.setpoint_latency import SetpointLatency

NODE_NAME = 'attitude_pd_node'
SETPOINTS = ('attitude', 'thrust')


@dataclass(frozen=True)
class HeldSetpoints:
    """The setpoints in force: stamp (ns), thrust (N), attitude [x, y, z, w]."""

    stamp_ns: int
    thrust: float
    attitude: np.ndarray


class AttitudePdNode(GraphNode):
    """Thin ROS shell around :class:`AttitudePD`."""

    def __init__(self, context: Context | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.params = ParameterBinding(
            self, ATTITUDE_NODE_PARAMS, lambda v: AttitudeNodeConfig.from_params(v, NODE_NAME),
            on_change=self.on_new_parameters, fixed=RUN_SHAPE)
        self.pd = AttitudePD(self.params.config.pd)
        self.states = StampedInputs(('orientation', 'rates'))
        self.setpoints = StampedInputs(SETPOINTS)
        self.held: HeldSetpoints | None = None
        self.failsafe_since: int | None = None  # stamp (ns) the failsafe hold began
        self.latency = SetpointLatency(self.params.config.setpoint_latency_warning_ns)
        self.gates = {
            'orientation': InputGate(topics.ODOMETRY, topics.WORLD_FRAME, quaternion=True),
            'rates': InputGate(topics.ODOMETRY, topics.BODY_FRAME),   # the child frame
            'attitude': InputGate(topics.ATTITUDE_SETPOINT, topics.WORLD_FRAME, quaternion=True),
            'thrust': InputGate(topics.THRUST_SETPOINT, topics.BODY_FRAME)}
        self.waiting: tuple[float, int] | None = None  # (since, stamp) while setpoints are due
        self.served: tuple[float, int] | None = None   # (when, stamp) of the last lockstep wrench
        self.wrench_pub = self.publisher(WrenchStamped, topics.WRENCH_COMMAND, STREAM_QOS)
        self.subscription(Odometry, topics.ODOMETRY, self.on_odometry, raw=True)
        self.subscription(QuaternionStamped, topics.ATTITUDE_SETPOINT, self.on_attitude)
        self.subscription(Vector3Stamped, topics.THRUST_SETPOINT, self.on_thrust)
        self.report_silent_peers(lambda: self.params.config.peer_timeout, self.awaited)
        pd = self.params.config.pd
        self.get_logger().info(f'K_p = {pd.kp:g} N m/rad, K_d = {pd.kd:g} N m s/rad, torque limit '
                               f'{pd.torque_limit.tolist()} N m, '
                               f"{'lockstep' if self.params.config.lockstep else 'real time'}")

    def on_new_parameters(self, config: AttitudeNodeConfig) -> None:
        self.pd = AttitudePD(config.pd)
        self.latency.warning_ns = config.setpoint_latency_warning_ns

    def close(self) -> None:
        summary = self.latency.summary()
        if summary is not None:
            self.get_logger().info(summary)

    def on_odometry(self, data: bytes) -> None:
        """Store the orientation (frame_id) and the body rates (child_frame_id) of a state."""
        t, (frame_id, child_frame_id), values = read_flat(data, Odometry)
        self.store(self.states, 'orientation', t, frame_id, np.array(values[ORIENTATION]))
        self.store(self.states, 'rates', t, child_frame_id, np.array(values[ANGULAR]))

    def on_attitude(self, msg: QuaternionStamped) -> None:
        self.store(self.setpoints, 'attitude', stamp_ns(msg.header.stamp), msg.header.frame_id,
                   xyzw(msg.quaternion))

    def on_thrust(self, msg: Vector3Stamped) -> None:
        self.store(self.setpoints, 'thrust', stamp_ns(msg.header.stamp), msg.header.frame_id,
                   msg.vector.z)

    def store(self, table: StampedInputs, name: str, t: int, frame_id: str, value) -> None:
        """Keep a valid input under its stamp, then serve what is complete."""
        value = self.admit(self.gates[name], t, frame_id, value)
        if value is not None:
            table.put(name, t, value)
            self.serve()

    def serve(self) -> None:
        """Publish a wrench for every complete state, oldest first, once its setpoints hold."""
        config = self.params.config
        for t in self.states.stamps('orientation'):
            if not self.states.complete(t):
                continue
            self.take_setpoints(t)
            tick = t % config.period_ns == 0
            if self.held is None or (tick and config.lockstep and self.held.stamp_ns != t):
                if self.waiting is None:
                    self.waiting = (time.monotonic(), t)
                if config.lockstep:
                    return  # wait for the setpoints stamped t
                self.states.drop_through(t)   # real time: no setpoints yet, no wrench
                continue
            self.waiting = None
            attitude = self.states.get('orientation', t)
            thrust, setpoint = self.setpoints_in_force(t, attitude)
            torque = self.pd.torque(attitude, self.states.get('rates', t), setpoint)
            self.states.drop_through(t)
            wrench = wrench_bytes(t, thrust, torque)
            if config.lockstep:
                self.publish_acked(self.wrench_pub, wrench)
                self.served = (time.monotonic(), t)
            else:
                self.wrench_pub.publish(wrench)

    def setpoints_in_force(self, t: int, attitude: np.ndarray) -> tuple[float, np.ndarray]:
        """Return the held setpoints, or the failsafe hold once they are older than the timeout."""
        config = self.params.config
        stale = t - self.held.stamp_ns > config.setpoint_timeout_ns
        log = self.get_logger()
        if stale and self.failsafe_since is None:
            self.failsafe_since = t
            log.warn(f'no setpoints since t = {self.held.stamp_ns / 1e9:.2f} s (timeout '
                     f'{config.setpoint_timeout_ns / 1e9:g} s): holding a level attitude at '
                     f'hover thrust {config.hover_thrust:g} N from t = {t / 1e9:.3f} s')
        elif not stale and self.failsafe_since is not None:
            log.info(f'setpoints back at t = {self.held.stamp_ns / 1e9:.2f} s: failsafe hold '
                     f'of {(t - self.failsafe_since) / 1e9:.2f} s ended')
            self.failsafe_since = None
        if stale:
            return config.hover_thrust, level_attitude(attitude)
        return self.held.thrust, self.held.attitude

    def awaited(self) -> tuple[float, str] | None:
        """
        Return what the PD waits for in lockstep, since when (GraphNode.report_silent_peers).

        The setpoints of a state held at a tick, or, with no state held, the next state
        after the last wrench: naming it also makes the PD catch up on it (``CatchUp``), so
        a state the transport lost in flight comes from the simulator's history instead of
        stalling the loop for good.
        """
        if self.waiting is not None:
            since, t = self.waiting
            return since, (f'no {topics.ATTITUDE_SETPOINT} and {topics.THRUST_SETPOINT} stamped '
                           f'{t / 1e9:.2f} s (is smc_guidance_node running?)')
        if self.served is None or self.states.stamps('orientation'):
            return None
        since, t = self.served
        return since, (f'no {topics.ODOMETRY} after the one stamped {t / 1e9:.3f} s '
                       f'(is quad_sim_node running?)')

    def take_setpoints(self, t: int) -> None:
        """
        Hold the newest complete pair of setpoints stamped t or earlier.

        In real-time mode, note how late the newly held setpoints are (first used at t).
        """
        taken = None
        for s in self.setpoints.stamps('attitude'):
            if s <= t and self.setpoints.complete(s):
                taken = s
                self.held = HeldSetpoints(s, self.setpoints.get('thrust', s),
                                          self.setpoints.get('attitude', s))
                self.setpoints.drop_through(s)
        if taken is None or self.params.config.lockstep:
            return
        late = self.latency.add(taken, t)
        if late is not None:
            self.get_logger().warn(
                f'setpoints stamped {taken / 1e9:.2f} s first applied at {t / 1e9:.3f} s: '
                f'{late / 1e6:.0f} ms late (warning above {self.latency.warning_ns / 1e6:g} ms; '
                f'eq. 23 assumes none: lower the real-time factor or the load)',
                throttle_duration_sec=1.0)


def main(argv: list[str] | None = None) -> int:
    return run_node(NODE_NAME, AttitudePdNode, argv)


if __name__ == '__main__':
    sys.exit(main())
