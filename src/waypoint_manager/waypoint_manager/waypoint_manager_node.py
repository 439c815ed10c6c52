"""
``waypoint_manager_node``: judges the state of every guidance tick against eq. 19.

Subscribes ``/quad/pose`` and ``/quad/twist``; at each tick (stamp a whole multiple of T) it
judges that state, then publishes the active waypoint ``/waypoints/active`` and the mission
status ``/mission/status`` stamped with the state's stamp. ``/waypoints/path`` (the whole
mission, for RViz and Foxglove) is latched once at start, ``/waypoints/markers`` (the
detection spheres, the active one highlighted) at start and whenever a waypoint is
detected.

Faults: a pose or twist with NaN/inf, a frame other than ``world`` or a stamp going
backwards is rejected with a throttled warning (the last valid input stands in for bad
content). With ``progress_file`` set, the progress is kept there after every detection and a
restarted node resumes the mission from it (``mission_progress.py``). A ``ros2 param set``
that changes the waypoints starts the new mission at w1; other changes keep the progress.
"""

from __future__ import annotations

import pathlib
import sys
import time
from typing import NamedTuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped, TwistStamped
from nav_msgs.msg import Path
import numpy as np
from quad_common import topics
from quad_common.input_gate import InputGate
from quad_common.params import ConfigError, resolve, seconds_to_ns
from quad_common.ros_conversions import point, ros_time, xyz
from quad_common.ros_main import GraphNode, run_node
from quad_common.ros_params import ParameterBinding
from quad_common.ros_qos import LATCHED_QOS, STREAM_QOS
from quad_common.shared_params import PEER_TIMEOUT, RUN_SHAPE
from quad_common.stamp_sync import StampedInputs
from rclpy.context import Context
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray
from waypoint_manager.mission_progress import (load_progress, MissionProgress, PROGRESS_FILE,
                                               STATUS_CONSUMERS, WAYPOINT_NODE_PARAMS)
from waypoint_manager.waypoint_markers import waypoint_markers
from waypoint_manager.waypoint_sequence import WaypointConfig, WaypointSequencer

NODE_NAME = 'waypoint_manager_node'
STATUS_NAME = 'waypoint_manager: mission'


class WaypointNodeSetup(NamedTuple):
    """The node's validated parameters."""

    mission: WaypointConfig
    progress_file: pathlib.Path | None       # None: progress not kept
    status_consumers: tuple[str, ...]        # node names the first tick waits for
    peer_timeout: float                      # wall s a tick's state may be missing


def build_config(values) -> WaypointNodeSetup:
    """Return the node's parameters, validated (one-line ConfigError)."""
    node = resolve((PROGRESS_FILE, STATUS_CONSUMERS, PEER_TIMEOUT), values, NODE_NAME)
    progress_file = node['progress_file']
    if progress_file and not pathlib.Path(progress_file).parent.is_dir():
        raise ConfigError(f'{NODE_NAME}.progress_file: expected a file in an existing folder, '
                          f'got {progress_file!r}')
    return WaypointNodeSetup(WaypointConfig.from_params(values, NODE_NAME),
                             pathlib.Path(progress_file) if progress_file else None,
                             tuple(node['status_consumers']), node['peer_timeout'])


class WaypointManagerNode(GraphNode):
    """Thin ROS shell around :class:`WaypointSequencer`."""

    def __init__(self, context: Context | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.params = ParameterBinding(self, WAYPOINT_NODE_PARAMS, build_config,
                                       on_change=self.on_new_parameters, fixed=RUN_SHAPE)
        config, self.progress_file = self.params.config[:2]
        self.sequencer = WaypointSequencer(config)
        self.judged_through = -1   # ticks up to here were judged before a restart
        self.resume()
        self.period_ns = seconds_to_ns(config.sampling_time)
        self.inputs = StampedInputs(('pose', 'twist'))
        self.gates = {'pose': InputGate(topics.POSE, topics.WORLD_FRAME),
                      'twist': InputGate(topics.TWIST, topics.WORLD_FRAME)}
        # Per-tick streams (TRANSIENT_LOCAL like every publisher here): a node (re)started in
        # flight catches up on the latest from the history (GraphNode.subscription).
        self.active_pub = self.publisher(PointStamped, topics.ACTIVE_WAYPOINT, STREAM_QOS)
        self.status_pub = self.publisher(DiagnosticArray, topics.MISSION_STATUS, STREAM_QOS)
        self.path_pub = self.publisher(Path, topics.PATH, LATCHED_QOS)
        self.markers_pub = self.publisher(MarkerArray, topics.MARKERS, LATCHED_QOS)
        self.serve_until_heard(self.serve, 0.01)
        self.subscribe_at_ticks(PoseStamped, topics.POSE, self.on_pose)
        self.subscribe_at_ticks(TwistStamped, topics.TWIST, self.on_twist)
        self.judged: tuple[float, int] | None = None   # (when, stamp) of the last tick judged
        self.report_silent_peers(lambda: self.params.config.peer_timeout, self.awaited)
        self.publish_path()
        self.get_logger().info(f'mission of {len(config.waypoints)} waypoints, '
                               f'detection radius {config.detection_radius:g} m')

    def resume(self) -> None:
        """Take up the progress a previous run of this node kept in ``progress_file``."""
        if self.progress_file is None:
            return
        progress = load_progress(self.progress_file, self.sequencer.config)
        if progress is None:
            return
        progress.restore(self.sequencer)
        self.judged_through = progress.judged_through
        detected = ', '.join(f'w{j + 1} at {k * self.sequencer.config.sampling_time:.2f} s'
                             for j, k in enumerate(progress.detection_ticks)) or 'none'
        self.get_logger().warn(f'resuming the mission kept in {self.progress_file}: detected '
                               f'{detected}; active w{self.sequencer.active_index + 1}')

    def keep_progress(self) -> None:
        if self.progress_file is None:
            return
        try:
            MissionProgress.of(self.sequencer).save(self.progress_file)
        except OSError as err:
            self.get_logger().error(f'cannot keep the mission progress in '
                                    f'{self.progress_file}: {err.strerror}')

    def on_new_parameters(self, new: WaypointNodeSetup) -> None:
        config, self.progress_file = new[:2]
        old = self.sequencer
        self.sequencer = WaypointSequencer(config)
        if np.array_equal(old.config.waypoints, config.waypoints):
            MissionProgress.of(old).restore(self.sequencer)
            self.get_logger().info('new parameters: the mission goes on')
        else:
            self.get_logger().warn(f'new mission of {len(config.waypoints)} waypoints: '
                                   f'w1 {config.waypoints[0].tolist()} active')
            self.publish_path()
        self.keep_progress()

    def publish_path(self) -> None:
        header = Header(stamp=ros_time(0), frame_id=topics.WORLD_FRAME)
        path = Path(header=header)
        for w in self.sequencer.config.waypoints:
            pose = PoseStamped(header=header)
            pose.pose.position = point(w)
            pose.pose.orientation.w = 1.0
            path.poses.append(pose)
        self.path_pub.publish(path)
        self.publish_markers(0)

    def publish_markers(self, t: int) -> None:
        """Publish the detection spheres as they stand after judging the state at ``t`` (ns)."""
        seq = self.sequencer
        self.markers_pub.publish(waypoint_markers(
            seq.config.waypoints, seq.config.detection_radius, seq.active_index,
            len(seq.detection_ticks), Header(stamp=ros_time(t), frame_id=topics.WORLD_FRAME)))

    def on_pose(self, t: int, msg: PoseStamped) -> None:
        self.store('pose', t, msg.header.frame_id, xyz(msg.pose.position))

    def on_twist(self, t: int, msg: TwistStamped) -> None:
        self.store('twist', t, msg.header.frame_id, xyz(msg.twist.linear))

    def store(self, name: str, t: int, frame_id: str, value) -> None:
        """Keep a tick's valid input; judge the tick once both its pose and twist are in."""
        if t // self.period_ns <= self.judged_through:
            return  # judged before a restart
        value = self.admit(self.gates[name], t, frame_id, value)
        if value is None:
            return
        self.inputs.put(name, t, value)
        self.serve()

    def serve(self) -> None:
        """
        Judge every complete tick in order, once the first tick's audience hears us.

        Before the first tick, the nodes of ``status_consumers`` must subscribe to the active
        waypoint and the status, and every output must have matched the subscriptions the
        graph shows (``GraphNode.audience_heard``); a timer retries meanwhile.
        """
        complete = [t for t in self.inputs.stamps('pose') if self.inputs.complete(t)]
        if not complete or not self.audience_heard(
                self.params.config.status_consumers, (self.active_pub, self.status_pub),
                f'{topics.ACTIVE_WAYPOINT} and {topics.MISSION_STATUS}'):
            return
        for t in complete:
            self.judge(t)

    def judge(self, t: int) -> None:
        k = t // self.period_ns
        before = self.sequencer.active_index
        was_complete = self.sequencer.complete
        detected = self.sequencer.judge(k, self.inputs.get('pose', t), self.inputs.get('twist', t))
        self.inputs.drop_through(t)
        self.judged = (time.monotonic(), t)
        if detected or (self.sequencer.complete and not was_complete):
            self.keep_progress()
        if detected:
            self.publish_markers(t)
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

    def awaited(self) -> tuple[float, str] | None:
        """
        Return what the next tick lacks, since the last one was judged (report_silent_peers).

        Naming it also makes the node catch up on it (``CatchUp``): a tick's state the
        transport lost in flight comes from the simulator's history instead of stalling the
        lockstep loop, which waits for this node's status, for good.
        """
        if self.judged is None:
            return None
        since, last = self.judged
        t = last + self.period_ns
        missing = [self.gates[name].topic for name in ('pose', 'twist')
                   if not self.inputs.has(name, t)]
        if not missing:
            return None
        return since, (f"not judging the tick: no {', '.join(missing)} stamped {t / 1e9:.2f} s "
                       f'(is quad_sim_node running?)')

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
