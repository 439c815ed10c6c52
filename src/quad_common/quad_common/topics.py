"""
The topic contract of the node graph: names, message types and frames, in one place.

Types are given as ROS 2 type names (``package/msg/Type``), so this module imports no ROS.
"""

from __future__ import annotations

WORLD_FRAME = 'world'      # S_G, ENU, z up
BODY_FRAME = 'base_link'   # S_B, x forward, y left, z up

CLOCK = '/clock'
POSE = '/quad/pose'
TWIST = '/quad/twist'
ODOMETRY = '/quad/odometry'  # every attitude step; twist in base_link (REP-105)
GROUND_TRUTH = '/quad/ground_truth'  # the true state at every observation, for the bag
WIND = '/quad/wind'
ACTIVE_WAYPOINT = '/waypoints/active'
PATH = '/waypoints/path'
MARKERS = '/waypoints/markers'
MISSION_STATUS = '/mission/status'
ATTITUDE_SETPOINT = '/guidance/attitude_setpoint'
THRUST_SETPOINT = '/guidance/thrust_setpoint'
SLIDING_SURFACE = '/guidance/sliding_surface'
CONTROL_INPUT = '/guidance/control_input'
WRENCH_COMMAND = '/attitude/wrench_command'

TOPIC_TYPES: dict[str, str] = {
    CLOCK: 'rosgraph_msgs/msg/Clock',
    POSE: 'geometry_msgs/msg/PoseStamped',
    TWIST: 'geometry_msgs/msg/TwistStamped',
    ODOMETRY: 'nav_msgs/msg/Odometry',
    GROUND_TRUTH: 'nav_msgs/msg/Odometry',
    WIND: 'geometry_msgs/msg/Vector3Stamped',
    ACTIVE_WAYPOINT: 'geometry_msgs/msg/PointStamped',
    PATH: 'nav_msgs/msg/Path',
    MARKERS: 'visualization_msgs/msg/MarkerArray',
    MISSION_STATUS: 'diagnostic_msgs/msg/DiagnosticArray',
    ATTITUDE_SETPOINT: 'geometry_msgs/msg/QuaternionStamped',
    THRUST_SETPOINT: 'geometry_msgs/msg/Vector3Stamped',
    SLIDING_SURFACE: 'geometry_msgs/msg/Vector3Stamped',
    CONTROL_INPUT: 'geometry_msgs/msg/Vector3Stamped',
    WRENCH_COMMAND: 'geometry_msgs/msg/WrenchStamped',
}
"""Every topic of the contract; the recorder records all of them."""

RECORDER_READY = '/mcap_recorder/ready'
"""std_msgs/Bool, latched: True once the recorder has matched a publisher on every topic it
records. A lockstep simulator told to wait for it starts only then, so no early message is
lost to a recorder whose subscriptions matched late. Not part of the recorded contract."""

LATCHED_TOPICS = frozenset({PATH, MARKERS})
"""Published once or on a change, TRANSIENT_LOCAL depth 1 on both sides (REP-2003's latched
data): late subscribers get the last message."""
