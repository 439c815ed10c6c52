"""The Jazzy-safe ``main()`` shared by every node executable.

``rclpy.init`` then spin; SIGINT (Ctrl-C) and SIGTERM end the spin quietly (exit 0),
``ExternalShutdownException`` exits 1, and ``finally`` flushes the publishers, destroys the
node and calls ``rclpy.try_shutdown`` (``with rclpy.init()`` breaks on Jazzy, ros2/demos#808).
rclpy's own signal handlers are off so that the context is still alive in ``finally`` (ours
only raise a flag the spin loop checks, so no callback is ever interrupted halfway): what a
node published is acknowledged by its subscribers (the recorder) before the process ends.
A :class:`ConfigError` raised while the node is built is a user mistake: one line on stderr
and exit status 2, no traceback. A node ends the spin itself with :meth:`GraphNode.finish`.
"""

from __future__ import annotations

import signal
import sys
import time
from typing import Any, Callable

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from quad_common.input_gate import InputGate
from quad_common.params import ConfigError
from quad_common.ros_conversions import at_ticks
from quad_common.ros_qos import INPUT_QOS, STREAM_HISTORY

try:  # the C++ events executor (rclpy >= 7.1 backport): several times less overhead
    from rclpy.experimental import EventsExecutor as _Executor
except ImportError:  # pragma: no cover - older rclpy
    _Executor = SingleThreadedExecutor

EXIT_CONFIG_ERROR = 2
ACK_TIMEOUT_S = 2.0
"""Wall s a lockstep publisher waits for its subscribers' acknowledgements (then goes on)."""
STEADY_CLOCK = Clock(clock_type=ClockType.STEADY_TIME)
"""For wall-clock timers: a node on sim time would not fire a ROS-time timer while sim time
stands still."""


class StopRequest:
    """Set by SIGINT/SIGTERM (counted: a second signal cuts short any wind-down)."""

    def __init__(self) -> None:
        self.count = 0

    def __call__(self, signum: int, frame: object) -> None:
        self.count += 1


class GraphNode(Node):
    """A node that can end its own spin (``finish``) and flush its publishers on the way out.

    Subclasses may override :meth:`wind_down` (work after the spin ends, while the context is
    alive, e.g. draining a queue) and :meth:`close` (always called before destruction).
    """

    exit_code: int | None = None

    def admit(self, gate: InputGate, stamp_ns: int, frame_id: str, values: Any) -> Any:
        """``values`` if the message is valid input, the last valid input in place of bad
        content, or None to drop it; a throttled warning says what was rejected."""
        admission = gate.admit(stamp_ns, frame_id, values, time.monotonic())
        if admission.warning is not None:
            self.get_logger().warn(admission.warning)
        return admission.value

    def finish(self, code: int) -> None:
        """Stop spinning after the current callback; ``main`` returns ``code``."""
        if self.exit_code is None:
            self.exit_code = code

    def publish_acked(self, publisher: Any, message: Any, count: int) -> None:
        """Publish ``message``, the ``count``-th on ``publisher``; every half history, wait
        until its reliable subscribers acknowledged what it published (at most
        ``ACK_TIMEOUT_S``). Lockstep flow control for the inner loop's streams: a reader
        starved of CPU (the recorder on a busy machine) then slows the loop instead of losing
        what the KEEP_LAST history of ``STREAM_HISTORY`` messages could no longer hold
        (measured: 50 of 16 401 odometry messages and wrenches of a 500 Hz flight lost at a
        load average of 26 without it). Wall-clock pacing only: the results do not change."""
        publisher.publish(message)
        if count % (STREAM_HISTORY // 2) == 0:
            publisher.wait_for_all_acked(Duration(nanoseconds=int(ACK_TIMEOUT_S * 1e9)))

    def flush_publishers(self, timeout_s: float = 2.0) -> None:
        """Wait until every subscriber acknowledged what we published (reliable QoS)."""
        for publisher in self.publishers:
            publisher.wait_for_all_acked(Duration(nanoseconds=int(timeout_s * 1e9)))

    def report_silent_peers(self, timeout_s: Callable[[], float],
                            awaited: Callable[[], tuple[float, str] | None]) -> None:
        """Name what the node waits for, once every ``timeout_s()`` of wall time it stays missing.

        ``awaited()`` returns None when nothing is awaited, else (since when, on
        ``time.monotonic``; what is missing and from whom). Wall time, not sim time: in
        lockstep a silent peer stops sim time too.
        """
        last_report = [0.0]

        def check() -> None:
            waiting = awaited()
            if waiting is None or self.exit_code is not None:
                return
            since, text = waiting
            now, timeout = time.monotonic(), timeout_s()
            if now - since >= timeout and now - last_report[0] >= timeout:
                last_report[0] = now
                self.get_logger().error(f'{text} (waited {now - since:.0f} s of wall time)')
        self.create_timer(0.25, check, clock=STEADY_CLOCK)

    def subscribe_at_ticks(self, msg_type: type, topic: str,
                           callback: Callable[[int, Any], None]) -> None:
        """Subscribe ``callback(stamp_ns, message)`` to the messages stamped on a guidance tick.

        Raw subscription: the stamp is read from the bytes and only tick messages are
        deserialized (``ros_conversions.at_ticks``); ticks follow ``self.period_ns`` (ns).
        """
        self.create_subscription(msg_type, topic,
                                 at_ticks(msg_type, lambda: self.period_ns, callback),
                                 INPUT_QOS, raw=True)

    def wind_down(self, executor: Executor, stop: StopRequest) -> None:
        """Called once the spin has ended normally; the default does nothing."""

    def close(self) -> None:
        """Called before the node is destroyed, however the run ended; the default does nothing."""


def run_node(name: str, factory: Callable[[], GraphNode], argv: list[str] | None = None) -> int:
    """Build the node with ``factory`` and spin it until Ctrl-C, SIGTERM or ``finish``."""
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopRequest()
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    node = None
    code = 0
    try:
        node = factory()
        executor = _Executor()
        executor.add_node(node)
        while node.exit_code is None and not stop.count and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        node.wind_down(executor, stop)
        code = node.exit_code or 0
    except ConfigError as err:
        print(f'{name}: error: {err}', file=sys.stderr)
        code = EXIT_CONFIG_ERROR
    except ExternalShutdownException:
        code = 1
    finally:
        if node is not None:
            node.close()
            code = node.exit_code if node.exit_code not in (None, 0) else code
            node.flush_publishers()
            node.get_logger().info(f'{time.process_time():.2f} s of CPU time')
            node.destroy_node()
        rclpy.try_shutdown()
    return code
