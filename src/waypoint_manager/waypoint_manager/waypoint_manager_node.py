"""``waypoint_manager_node``: judges the state of every guidance tick against eq. 19.

Subscribes ``/quad/pose`` and ``/quad/twist``; at each tick (stamp a whole multiple of T) it
judges that state, then publishes the active waypoint ``/waypoints/active`` and the mission
status ``/mission/status`` stamped with the state's stamp. ``/waypoints/path`` (the whole
mission, for RViz and Foxglove) is latched once at start.
"""

from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped, TwistStamped
from nav_msgs.msg import Path
from std_msgs.msg import Header

from quad_common import topics
from quad_common.params import seconds_to_ns
from quad_common.ros_conversions import point, ros_time, xyz
from quad_common.ros_main import GraphNode, run_node
from quad_common.ros_params import ParameterBinding
from quad_common.ros_qos import LATCHED_QOS, STREAM_QOS
from quad_common.stamp_sync import StampedInputs
from waypoint_manager.waypoint_sequence import (
    WAYPOINT_PARAMS, WaypointConfig, WaypointSequencer)

NODE_NAME = 'waypoint_manager_node'
STATUS_NAME = 'waypoint_manager: mission'


class WaypointManagerNode(GraphNode):
    """Thin ROS shell around :class:`WaypointSequencer`."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self.params = ParameterBinding(
            self, WAYPOINT_PARAMS, lambda v: WaypointConfig.from_params(v, NODE_NAME))
        config = self.params.config
        self.sequencer = WaypointSequencer(config)
        self.period_ns = seconds_to_ns(config.sampling_time)
        self.inputs = StampedInputs(('pose', 'twist'))
        # A per-tick stream (TRANSIENT_LOCAL like every publisher here): its history lets a
        # recorder that matched late still get the first ticks.
        self.active_pub = self.create_publisher(PointStamped, topics.ACTIVE_WAYPOINT, STREAM_QOS)
        self.status_pub = self.create_publisher(DiagnosticArray, topics.MISSION_STATUS,
                                                STREAM_QOS)
        self.path_pub = self.create_publisher(Path, topics.PATH, LATCHED_QOS)
        self.subscribe_at_ticks(PoseStamped, topics.POSE, self.on_pose)
        self.subscribe_at_ticks(TwistStamped, topics.TWIST, self.on_twist)
        self.publish_path()
        self.get_logger().info(f'mission of {len(config.waypoints)} waypoints, '
                               f'detection radius {config.detection_radius:g} m')

    def publish_path(self) -> None:
        header = Header(stamp=ros_time(0), frame_id=topics.WORLD_FRAME)
        path = Path(header=header)
        for w in self.sequencer.config.waypoints:
            pose = PoseStamped(header=header)
            pose.pose.position = point(w)
            pose.pose.orientation.w = 1.0
            path.poses.append(pose)
        self.path_pub.publish(path)

    def on_pose(self, t: int, msg: PoseStamped) -> None:
        self.store('pose', t, xyz(msg.pose.position))

    def on_twist(self, t: int, msg: TwistStamped) -> None:
        self.store('twist', t, xyz(msg.twist.linear))

    def store(self, name: str, t: int, value) -> None:
        """Keep a tick's input; judge the tick once both its pose and twist are in."""
        self.inputs.put(name, t, value)
        if self.inputs.complete(t):
            self.judge(t)

    def judge(self, t: int) -> None:
        k = t // self.period_ns
        before = self.sequencer.active_index
        was_complete = self.sequencer.complete
        detected = self.sequencer.judge(k, self.inputs.get('pose', t), self.inputs.get('twist', t))
        self.inputs.drop_through(t)
        stamp = ros_time(t)
        self.active_pub.publish(PointStamped(
            header=Header(stamp=stamp, frame_id=topics.WORLD_FRAME),
            point=point(self.sequencer.active_waypoint)))
        self.status_pub.publish(self.status(stamp))
        log = self.get_logger()
        if detected:
            log.info(f'w{before + 1} detected at t = {t / 1e9:.2f} s (k = {k})')
        if self.sequencer.active_index != before:
            log.info(f'active waypoint w{self.sequencer.active_index + 1} '
                     f'{self.sequencer.active_waypoint.tolist()}')
        if self.sequencer.complete and not was_complete:
            log.info(f'mission complete at t = {t / 1e9:.2f} s')

    def status(self, stamp) -> DiagnosticArray:
        seq = self.sequencer
        q = len(seq.config.waypoints)
        if seq.complete:
            text = f'complete at {seq.complete_tick * self.period_ns / 1e9:.2f} s'
        else:
            text = f'pursuing w{seq.active_index + 1} of {q}'
        values = [KeyValue(key='active_waypoint', value=str(seq.active_index + 1)),
                  KeyValue(key='waypoints', value=str(q)),
                  KeyValue(key='detected', value=str(len(seq.detection_ticks))),
                  KeyValue(key='complete', value=str(seq.complete).lower())]
        return DiagnosticArray(
            header=Header(stamp=stamp, frame_id=topics.WORLD_FRAME),
            status=[DiagnosticStatus(level=DiagnosticStatus.OK, name=STATUS_NAME, message=text,
                                     hardware_id='quadrotor', values=values)])


def main(argv: list[str] | None = None) -> int:
    return run_node(NODE_NAME, WaypointManagerNode, argv)


if __name__ == '__main__':
    sys.exit(main())
