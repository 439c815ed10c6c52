"""
rclpy node ``mcap_recorder``: record topics into a rosbag2-compatible MCAP bag directory.

``ros2 run mcap_bag mcap_recorder --ros-args -p bag_dir:=runs/flight1`` records every topic of
the contract (:data:`quad_common.topics.TOPIC_TYPES`) as serialized bytes (no deserialization)
into ``runs/flight1/flight1_0.mcap`` with ``metadata.yaml`` beside it; ``-p topics:="[...]"``
picks topics (a name outside the contract may be any type). Each topic is subscribed once the
graph shows a publisher of it (of the contract's type for a contract topic), with the QoS its
publishers offer, as rosbag2 adapts: TRANSIENT_LOCAL when every publisher offers it (ours do),
so what a publisher sent before the recorder matched it (a node restarted in flight answers
at once, and the recorder may discover it a second later) comes from the publisher's history;
VOLATILE for a volatile publisher (an external plant), BEST_EFFORT when any publisher is
best-effort. ``qos_overrides./<topic>.subscription.*`` changes what it asks for. The
log time of a message is its header stamp in sim time (:func:`quad_common.cdr.stamp_ns_from_cdr`);
for a type without a leading stamp, the latest /clock the recorder recorded. One that comes
before the first /clock is held (at most ``UNCLOCKED_HOLD`` messages) and written at that first
/clock, so its log time comes from the same sequence as the later ones' and their order stays;
without /clock among the recorded topics, or past the hold, it is the node's clock.

Stop with SIGINT or SIGTERM: the node first drains (keeps taking messages until none arrived
for 0.3 s of wall time, at most 5 s; a second signal ends the drain), then finishes the MCAP
file and metadata.yaml, logs the per-topic counts and exits 0. A bad parameter, or a bag_dir
that exists or cannot be created (read-only, not a directory), is one line
``mcap_recorder: error: bag_dir: ...`` and exit 2, before anything is recorded. A write that
fails while recording (disk full) is one error line naming the file; the recorder stops, leaves
the file as it is (readable up to its last complete chunk, like a crashed recorder's) and
exits 1.

Loss window (SIGKILL, power loss): the open chunk, at most ``chunk_size`` bytes of message
records (the data plus 31 B each); every message received before those is in a completed
chunk on disk and is read back by ``bag_replay`` and ``analyze``. The paper mission records
390 messages, 100 kB of records, per second of sim time at its 100 Hz attitude loop (the
724-byte /quad/odometry is most of it), so the default 256 KiB chunk is 2.6 s of sim time;
at 500 Hz, 1190 messages and 445 kB: 0.59 s. Messages still queued for the recorder when it
dies are lost as well (normally none: it keeps up). Measured in ``test/test_bag_faults.py``.
The file layout and the MCAP writing are in :mod:`mcap_bag.bag_format` and
:mod:`mcap_bag.bag_writer`.
"""

from __future__ import annotations

from pathlib import Path
import sys
import time
from typing import Any, Callable

from mcap_bag import bag_format as fmt
from mcap_bag.bag_writer import (BagWriteError, BagWriter, CHUNK_COMPRESSION, DEFAULT_CHUNK_SIZE,
                                 LIBRARY)
from quad_common import topics
from quad_common.cdr import stamp_ns_from_cdr
from quad_common.params import ConfigError
from quad_common.ros_main import GraphNode, run_node, STEADY_CLOCK, StopRequest
from quad_common.ros_qos import LATCHED_QOS, offered_profile
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, ParameterType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import Executor
from rclpy.parameter import Parameter
from rclpy.qos import QoSPolicyKind, QoSProfile
from rclpy.utilities import remove_ros_args
from std_msgs.msg import Bool

PROG = 'mcap_recorder'
DRAIN_QUIET_S = 0.3       # wall s without a message that ends the drain
DRAIN_MAX_S = 5.0         # wall s after which the drain ends even if messages keep coming
DISCOVERY_PERIOD_S = 0.1  # wall s between graph checks for the topics not subscribed yet
READY_CHECK_S = 0.05      # wall s between checks that every topic has a matched publisher
UNCLOCKED_HOLD = 1000    # header-less messages held for the first /clock (then: node clock)
MIN_CHUNK_SIZE = 1024
MAX_CHUNK_SIZE = 64 * 1024 * 1024


def offered_qos_dict(profile: QoSProfile) -> dict[str, Any]:
    """Return a publisher's offered QoS (as the graph reports it) in rosbag2's version-9 form."""
    return fmt.qos_profile_dict(
        profile.history, profile.depth, profile.reliability, profile.durability,
        profile.deadline.nanoseconds, profile.lifespan.nanoseconds, profile.liveliness,
        profile.liveliness_lease_duration.nanoseconds, profile.avoid_ros_namespace_conventions)


class McapRecorder(GraphNode):
    """Subscribes to each topic with ``raw=True``, writes what arrives."""

    def __init__(self) -> None:
        super().__init__('mcap_recorder')
        if 'use_sim_time' not in self._parameter_overrides:
            # Our default is sim time; an explicit -p use_sim_time:=false still wins.
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, True)])
        bag_dir, topic_names, chunk_size = self._declare_parameters()
        self._pending = list(topic_names)    # (expanded) names not subscribed yet
        for name in topic_names:
            if name in topics.TOPIC_TYPES:
                try:
                    fmt.message_class(topics.TOPIC_TYPES[name])
                except fmt.BagFormatError as err:
                    raise ConfigError(f'topics: {name}: {err}') from None
        self.writer = BagWriter(bag_dir, chunk_size, custom_data={
            'recorder': LIBRARY,
            'log_time': 'header stamp of each message (sim time, ns); '
                        'for a type without one, the latest /clock (the first for '
                        'one that came before it)',
        })
        try:
            self.writer.create()
        except BagWriteError as err:
            raise ConfigError(f'bag_dir: {err}') from None
        self.last_message_wall = time.monotonic()
        self.failure: str | None = None    # why the bag cannot be written (the run ends, exit 1)
        self._latest_clock_ns: int | None = None
        # Header-less messages that came before the first /clock: (topic, type, data).
        self._unclocked: list[tuple[str, str, bytes]] = []
        self._holds = topics.CLOCK in topic_names
        self._warned_incompatible: set[str] = set()
        # Subscribed topic -> the offered QoS of the publishers the graph showed then.
        self._subscribed: dict[str, list[dict[str, Any]]] = {}
        # On the steady clock: with use_sim_time, a sim-time timer would wait for the sim.
        self._discovery_timer = self.create_timer(DISCOVERY_PERIOD_S, self._discover,
                                                  clock=STEADY_CLOCK)
        self.ready_pub = self.publisher(Bool, topics.RECORDER_READY, LATCHED_QOS)
        self.ready_pub.publish(Bool(data=False))
        self._ready_timer = self.create_timer(READY_CHECK_S, self._announce_ready,
                                              clock=STEADY_CLOCK)
        self.get_logger().info(
            f'recording {len(topic_names)} topics to {self.writer.bag_dir.resolve()} '
            f'({self.writer.file_name}, {CHUNK_COMPRESSION} chunks of {chunk_size} B: a crash '
            f'loses at most the open chunk); each is subscribed once it has a publisher')
        self._discover()

    def _declare_parameters(self) -> tuple[Path, list[str], int]:
        try:
            bag_dir = self.declare_parameter('bag_dir', '', ParameterDescriptor(
                type=ParameterType.PARAMETER_STRING, read_only=True,
                description='bag directory to create (must not exist yet): it gets '
                            'metadata.yaml and <name>_0.mcap; required')).value
            names = self.declare_parameter('topics', list(topics.TOPIC_TYPES), ParameterDescriptor(
                type=ParameterType.PARAMETER_STRING_ARRAY, read_only=True,
                description='topics to record; default: every topic of the contract '
                            '(quad_common.topics.TOPIC_TYPES)')).value
            chunk_size = self.declare_parameter(
                'chunk_size', DEFAULT_CHUNK_SIZE, ParameterDescriptor(
                    type=ParameterType.PARAMETER_INTEGER, read_only=True,
                    description='bytes of uncompressed message records per zstd-'
                                'compressed MCAP chunk; a crash loses at most the open chunk '
                                '(256 KiB: 2.6 s of sim time of the paper mission, which '
                                'records 100 kB per sim second at 100 Hz)',
                    integer_range=[IntegerRange(from_value=MIN_CHUNK_SIZE,
                                                to_value=MAX_CHUNK_SIZE, step=1)])).value
        except ParameterException as err:
            raise ConfigError(str(err).splitlines()[0]) from None
        if not bag_dir:
            raise ConfigError('bag_dir: required: the bag directory to create '
                              '(--ros-args -p bag_dir:=runs/my_bag)')
        names = list(names)
        if not names or len(set(names)) != len(names) or not all(names):
            raise ConfigError(f'topics: expected a non-empty list of distinct topic '
                              f'names, got {names!r}')
        expanded = []
        for name in names:
            try:
                expanded.append(self.resolve_topic_name(name, only_expand=True))
            except (NameValidationException, ValueError, RuntimeError) as err:
                raise ConfigError(f'topics: {name!r} is not a valid topic name '
                                  f'({str(err).splitlines()[0]})') from None
        return Path(bag_dir), expanded, int(chunk_size)

    def _subscribe(self, name: str, type_name: str, msg_class: type,
                   offered: list[QoSProfile]) -> None:
        """
        Subscribe to ``name`` (remapping applies) with the QoS that serves ``offered``.

        ``offered``: its publishers' profiles. The bag names it as resolved.
        """
        resolved = self.resolve_topic_name(name)
        qos = offered_profile(offered)
        # Only the incompatible-QoS event (rclpy's defaults add an incompatible-type handler
        # per subscription, which costs in every wait and tells a recorder nothing new).
        events = SubscriptionEventCallbacks(
            incompatible_qos=lambda info: self._on_incompatible_qos(resolved, info),
            use_default_callbacks=False)
        self.subscription(
            msg_class, name,
            self._make_callback(resolved, type_name, fmt.has_leading_stamp(type_name)),
            qos, catch_up=False, event_callbacks=events, raw=True)
        self._subscribed[resolved] = [offered_qos_dict(profile) for profile in offered]

    def _make_callback(self, name: str, type_name: str,
                       leading_stamp: bool) -> Callable[[bytes], None]:
        is_clock = name == topics.CLOCK

        def on_message(data: bytes) -> None:
            self.last_message_wall = time.monotonic()
            stamp = stamp_ns_from_cdr(data) if leading_stamp else None
            if stamp is None or stamp < 0:
                if self._holds and self._latest_clock_ns is None \
                        and len(self._unclocked) < UNCLOCKED_HOLD:
                    self._unclocked.append((name, type_name, bytes(data)))
                    return
                stamp = self._fallback_time_ns()
            self._write(name, type_name, data, stamp)
            if is_clock and self._latest_clock_ns is None:
                self._latest_clock_ns = stamp
                self._write_unclocked(stamp)
            elif is_clock:
                self._latest_clock_ns = stamp
        return on_message

    def _write(self, name: str, type_name: str, data: bytes, stamp: int) -> None:
        if self.failure is not None:
            return
        writer = self.writer
        try:
            if not writer.has_topic(name):
                writer.add_topic(name, type_name, self._offered(name))
            writer.write(name, data, stamp)
        except OSError as err:          # disk full, directory removed, ...
            self.failure = (f'cannot write the bag {writer.mcap_path} '
                            f'({err.strerror or err})')
            self.get_logger().error(
                f'{self.failure}: stopping; the file keeps what was written before, '
                f'readable up to its last complete chunk')
            self.finish(1)

    def _write_unclocked(self, stamp: int) -> None:
        """Write the held header-less messages at ``stamp``, in the order they came."""
        held, self._unclocked = self._unclocked, []
        for name, type_name, data in held:
            self._write(name, type_name, data, stamp)

    def _offered(self, name: str) -> list[dict[str, Any]]:
        """
        Return the offered QoS of ``name``'s publishers at its first message.

        Or else those the graph showed when it was subscribed (``_discover``): on a busy
        machine the first message can be taken after its publisher has left the graph (seen:
        an empty ``offered_qos_profiles`` once the publishing process had exited).
        """
        return [offered_qos_dict(info.qos_profile)
                for info in self.get_publishers_info_by_topic(name)] or self._subscribed[name]

    def _fallback_time_ns(self) -> int:
        if self._latest_clock_ns is not None:
            return self._latest_clock_ns
        return max(self.get_clock().now().nanoseconds, 0)

    def _announce_ready(self) -> None:
        """Publish ready (latched) once every recorded topic has a matched publisher."""
        if self._pending or any(s.get_publisher_count() == 0 for s in self.subscriptions):
            return
        self._ready_timer.cancel()
        self.ready_pub.publish(Bool(data=True))
        self.get_logger().info(f'every topic has a matched publisher: {topics.RECORDER_READY}')

    def _on_incompatible_qos(self, name: str, info: Any) -> None:
        if name in self._warned_incompatible:
            return
        self._warned_incompatible.add(name)
        policy = QoSPolicyKind(info.last_policy_kind).name.lower()
        self.get_logger().warning(
            f'{name}: a publisher offers a QoS the recorder cannot match ({policy}): its '
            f'messages are not recorded (qos_overrides.{name}.subscription.{policy} changes '
            f'what the recorder asks for)')

    def _discover(self) -> None:
        """
        Subscribe to each pending topic the graph shows a publisher of.

        With the QoS its publishers offer (``offered_profile``); a contract topic only to
        publishers of its contract type (a topic outside it takes the type the graph shows).
        """
        for name in list(self._pending):
            resolved = self.resolve_topic_name(name)
            infos = self.get_publishers_info_by_topic(resolved)
            type_name = topics.TOPIC_TYPES.get(name) or next(
                (info.topic_type for info in infos), None)
            offered = [info.qos_profile for info in infos if info.topic_type == type_name]
            if not offered:
                continue
            self._pending.remove(name)
            try:
                self._subscribe(name, type_name, fmt.message_class(type_name), offered)
            except fmt.BagFormatError as err:
                self.get_logger().error(f'{name}: not recorded: {err}')
                continue
            if name not in topics.TOPIC_TYPES:
                self.get_logger().info(f'{name}: found type {type_name}, recording it')
        if not self._pending:
            self._discovery_timer.cancel()

    def wind_down(self, executor: Executor, stop: StopRequest) -> None:
        """Drain: take messages until none came for DRAIN_QUIET_S (at most DRAIN_MAX_S)."""
        started = time.monotonic()
        # Spin at least DRAIN_QUIET_S / 2 even when the last message is long past.
        self.last_message_wall = max(self.last_message_wall, started - DRAIN_QUIET_S / 2)
        while stop.count < 2 and self.failure is None:
            now = time.monotonic()
            if now - self.last_message_wall >= DRAIN_QUIET_S:
                return
            if now - started >= DRAIN_MAX_S:
                self.get_logger().warning(
                    f'messages still arriving after {DRAIN_MAX_S:g} s of draining: stopping')
                return
            executor.spin_once(timeout_sec=DRAIN_QUIET_S / 6)

    def close(self) -> None:
        """Finish the bag and log what it holds."""
        if not self.writer.is_open:
            return
        if self._unclocked:                # no /clock came: at the node's clock
            self._write_unclocked(self._fallback_time_ns())
        if self.failure is not None:       # the file cannot grow: leave it as it is
            self.writer.abandon()
            return
        try:
            self.writer.close()
        except OSError as err:
            self.failure = (f'cannot finish the bag {self.writer.mcap_path} '
                            f'({err.strerror or err})')
            self.get_logger().error(self.failure)
            self.exit_code = 1
            return
        counts = self.writer.counts()
        for name, count in counts.items():
            self.get_logger().info(f'{name}: {count} messages')
        never = [name for name in self._subscribed if name not in counts] + self._pending
        if never:
            self.get_logger().info(f"no messages on {', '.join(never)}")
        total = sum(counts.values())
        self.get_logger().info(
            f"bag {self.writer.bag_dir.resolve()}: {total} message{'s' * (total != 1)} on "
            f"{len(counts)} topic{'s' * (len(counts) != 1)}")


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    extra = remove_ros_args(argv)[1:]
    if extra:
        print(f'{PROG}: error: unexpected arguments {extra}: parameters go after --ros-args, '
              f'e.g. {PROG} --ros-args -p bag_dir:=runs/my_bag', file=sys.stderr)
        return 2
    return run_node(PROG, McapRecorder, argv)


if __name__ == '__main__':
    sys.exit(main())
