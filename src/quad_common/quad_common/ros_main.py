"""
The Jazzy-safe ``main()`` shared by every node executable.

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

import copy
import signal
import sys
import time
from typing import Any, Callable, Iterable

from quad_common.input_gate import InputGate
from quad_common.params import ConfigError
from quad_common.ros_conversions import at_ticks, type_name
from quad_common.ros_qos import CATCH_UP_QOS, INPUT_QOS, OVERRIDES, serves
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile
from rclpy.qos_overriding_options import InvalidQosOverridesError
from rclpy.signals import SignalHandlerOptions

try:  # the C++ events executor (rclpy >= 7.1 backport): several times less overhead
    from rclpy.experimental import EventsExecutor as _Executor
except ImportError:  # pragma: no cover - older rclpy
    _Executor = SingleThreadedExecutor

EXIT_CONFIG_ERROR = 2
CATCH_UP_DELAY_S = 0.5
"""Wall s a caught-up message waits for the input's own subscription before it is used:
in flight the state comes every few ms; a stalled lockstep loop waits for ever."""
CATCH_UP_AGAIN_S = 1.0
"""Wall s a node waits for an input in flight before it catches up again (CatchUp)."""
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


class CatchUp:
    """
    What a loop input's catch-up subscription holds (GraphNode.subscription).

    It keeps the latest message from a TRANSIENT_LOCAL publisher's history and hands it to
    the consumer only if the input's own subscription has delivered nothing CATCH_UP_DELAY_S
    (wall) after it came: a node started after the step lockstep waits on was published gets
    that step, while a node whose input flows never sees the catch-up (which, with its depth
    of 1, may skip messages). It waits too until the node's publishers have matched every
    subscription the graph shows, so that what the node answers reaches the consumers that
    wait for it. Once the input's own subscription delivers, it is ended. A node that waits
    in flight (``report_silent_peers``) catches up again: a peer restarted meanwhile answered
    before this node's volatile subscription had matched it, and only its history has it.
    """

    def __init__(self, callback: Callable[[Any], None]) -> None:
        self.callback = callback
        self.subscription: Any = None
        self.delivered = False
        self.held: Any = None
        self.since = 0.0

    def hold(self, msg: Any) -> None:
        if not self.delivered:
            self.held, self.since = msg, time.monotonic()

    def due(self, now: float) -> bool:
        return self.held is not None and now - self.since >= CATCH_UP_DELAY_S

    def hand_over(self) -> None:
        if self.held is not None:
            msg, self.held = self.held, None
            self.callback(msg)


class GraphNode(Node):
    """
    A node that can end its own spin (``finish``) and flush its publishers on the way out.

    Subclasses may override :meth:`wind_down` (work after the spin ends, while the context is
    alive, e.g. draining a queue) and :meth:`close` (always called before destruction).
    """

    exit_code: int | None = None

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._inputs: list[tuple[type, str, Callable[[Any], None], dict]] = []  # catch_up
        self._catch_of: dict[int, CatchUp] = {}       # input index: its running catch-up
        self._outputs: list[Any] = []                 # the publishers made by publisher()
        self._acked_counts: dict[int, int] = {}       # id(publisher): messages publish_acked
        self._audience_heard = False                  # the first reply's (never re-checked)
        self._audience_reported = False
        self.create_timer(0.1, self._end_catch_up, clock=STEADY_CLOCK)

    def admit(self, gate: InputGate, stamp_ns: int, frame_id: str, values: Any) -> Any:
        """
        ``values`` if the message is valid input, the last valid input in place of bad content.

        Or None to drop it; a throttled warning says what was rejected.
        """
        admission = gate.admit(stamp_ns, frame_id, values, time.monotonic())
        if admission.warning is not None:
            self.get_logger().warn(admission.warning)
        return admission.value

    def finish(self, code: int) -> None:
        """Stop spinning after the current callback; ``main`` returns ``code``."""
        if self.exit_code is None:
            self.exit_code = code

    def publish_acked(self, publisher: Any, message: Any) -> None:
        """
        Publish ``message`` on ``publisher``; each time that makes its KEEP_LAST history full.

        (every ``depth`` messages on it), wait until its reliable subscribers acknowledged all it
        published (at most ``ACK_TIMEOUT_S``), so the next message overwrites nothing
        unacknowledged. Lockstep flow control for the inner loop's streams: a reader starved of CPU
        (the recorder on a busy machine) then slows the loop instead of losing messages (measured
        at a history of 100: 50 of 16 401 odometry messages and wrenches of a 500 Hz flight lost at
        a load average of 26 without it). Wall-clock pacing only: the results do not change.

        At a full history and not before: a Fast DDS reliable writer asks its readers for
        acknowledgements with every sample only once its history is full; before that, only
        its periodic heartbeat asks (every 3 s by default). Measured with one writer (depth
        500) and one reader on this VM: a wait after 30, 100 or 499 messages took 2.2-3.0 s,
        after 500 or 1000 messages 0.04-5.7 ms. Waiting at 90 % of the history, as this did
        before, timed out (2 s) on both lockstep streams in each of 3 runs checked, and cost 2 s
        of a 13 s flight.
        A KEEP_ALL writer blocks by itself when its resources are full: no wait here.
        """
        publisher.publish(message)
        qos = publisher.qos_profile
        if qos.history != HistoryPolicy.KEEP_LAST or qos.depth < 1:
            return
        count = self._acked_counts.get(id(publisher), 0) + 1
        self._acked_counts[id(publisher)] = count
        if count % qos.depth == 0:
            publisher.wait_for_all_acked(Duration(nanoseconds=int(ACK_TIMEOUT_S * 1e9)))

    def flush_publishers(self, timeout_s: float = 2.0) -> None:
        """Wait until every subscriber acknowledged what we published (reliable QoS)."""
        for publisher in self.publishers:
            publisher.wait_for_all_acked(Duration(nanoseconds=int(timeout_s * 1e9)))

    def publisher(self, msg_type: type, topic: str, qos: QoSProfile) -> Any:
        """Create a publisher whose QoS ``qos_overrides.<topic>.publisher.*`` parameters set."""
        publisher = self._overridable('publisher', topic, lambda profile: self.create_publisher(
            msg_type, topic, profile, qos_overriding_options=OVERRIDES), qos)
        self._outputs.append(publisher)
        return publisher

    def outputs_matched(self) -> bool:
        """
        Return whether every publisher has matched the subscriptions it can serve.

        Those are the subscriptions the graph shows whose type and QoS the publisher can
        serve (a subscription of another type never matches).
        """
        return all(publisher.get_subscription_count() >= sum(
            info.topic_type == type_name(publisher.msg_type)
            and serves(publisher.qos_profile, info.qos_profile)
            for info in self.get_subscriptions_info_by_topic(publisher.topic_name))
            for publisher in self._outputs)

    def audience_heard(self, nodes: Iterable[str], publishers: Iterable[Any], what: str) -> bool:
        """
        Whether the node's first reply may go out.

        Every node of ``nodes`` subscribes to the topic of each of ``publishers`` and every
        publisher of this node has matched each subscription the graph shows. Once true it stays
        true; while false, one line says what is awaited (``what``: the topics, in words).

        The first reply of a lockstep node waits for it: a plant that publishes its first
        state once it has matched our publishers may still be unknown to them, and what we
        send to its volatile subscriptions before they match is lost (seen: the guidance
        waited 11 ms after the first state of an external plant for the plant's
        subscriptions).
        """
        if not self._audience_heard:
            wanted = set(nodes)
            self._audience_heard = all(
                wanted <= {info.node_name for info in
                           self.get_subscriptions_info_by_topic(publisher.topic_name)}
                for publisher in publishers) and self.outputs_matched()
            if not self._audience_heard and not self._audience_reported:
                self._audience_reported = True
                self.get_logger().info(f'waiting for {sorted(wanted)} to subscribe to {what} '
                                       f'before the first tick')
        return self._audience_heard

    def serve_until_heard(self, serve: Callable[[], None], period_s: float) -> None:
        """
        Call ``serve`` every ``period_s`` of wall time until :meth:`audience_heard` holds.

        (a first tick that waited for its audience is served then).
        """
        def retry() -> None:
            serve()
            if self._audience_heard:
                timer.cancel()
        timer = self.create_timer(period_s, retry, clock=STEADY_CLOCK)

    def subscription(self, msg_type: type, topic: str, callback: Callable[[Any], None],
                     qos: QoSProfile = INPUT_QOS, catch_up: bool = True, **kwargs: Any) -> Any:
        """
        Return a subscription whose QoS ``qos_overrides.<topic>.subscription.*`` may change.

        ``catch_up`` (loop inputs): until this subscription delivers its first message, a
        second one (CATCH_UP_QOS) takes the latest message a TRANSIENT_LOCAL publisher holds,
        so a node started after it was published (a restart in flight) still gets the step
        lockstep waits on (see :class:`CatchUp`).
        """
        if not catch_up:
            return self._overridable('subscription', topic, lambda profile: (
                self.create_subscription(msg_type, topic, callback, profile,
                                         qos_overriding_options=OVERRIDES, **kwargs)), qos)
        index = len(self._inputs)
        self._inputs.append((msg_type, topic, callback, kwargs))
        self._start_catch_up(index)

        def regular(msg: Any) -> None:
            catch = self._catch_of.get(index)
            if catch is not None:
                catch.delivered, catch.held = True, None
            callback(msg)
        return self.subscription(msg_type, topic, regular, qos, catch_up=False, **kwargs)

    def _start_catch_up(self, index: int) -> None:
        msg_type, topic, callback, kwargs = self._inputs[index]
        catch = CatchUp(callback)
        # No event handler at all (rclpy's default one would warn of every volatile publisher,
        # which cannot serve the transient-local request). A handler of a subscription
        # destroyed while its event is queued makes the events executor raise InvalidHandle
        # out of spin_once, which ended a waypoint manager at start-up: 31 times in 4966
        # create-destroy cycles against a volatile publisher with the handler, 0 without.
        catch.subscription = self.create_subscription(
            msg_type, topic, catch.hold, CATCH_UP_QOS, event_callbacks=SubscriptionEventCallbacks(
                use_default_callbacks=False), **kwargs)
        self._catch_of[index] = catch

    def catch_up_again(self) -> None:
        """Start a catch-up subscription for every input that has none running."""
        for index in range(len(self._inputs)):
            if index not in self._catch_of:
                self._start_catch_up(index)

    def _end_catch_up(self) -> None:
        now = time.monotonic()
        due = [catch for catch in self._catch_of.values() if catch.due(now)]
        if due and self.outputs_matched():
            for catch in due:
                catch.hand_over()
        for index, catch in list(self._catch_of.items()):
            if catch.delivered:
                del self._catch_of[index]
                self.destroy_subscription(catch.subscription)

    def _overridable(self, role: str, topic: str, create: Callable[[QoSProfile], Any],
                     qos: QoSProfile) -> Any:
        """
        ``create(a copy of qos)`` (rclpy overrides the profile in place).

        A bad override is a user mistake: one line naming the parameter.
        """
        try:
            return create(copy.copy(qos))
        except (RuntimeError, ValueError, InvalidParameterTypeException,
                InvalidQosOverridesError) as err:
            name = f'qos_overrides.{self.resolve_topic_name(topic)}.{role}'
            raise ConfigError(f'{name}: {str(err).splitlines()[0]} (expected history '
                              f'keep_last/keep_all, depth >= 0, reliability reliable/'
                              f'best_effort, durability volatile/transient_local)') from None

    def report_silent_peers(self, timeout_s: Callable[[], float],
                            awaited: Callable[[], tuple[float, str] | None]) -> None:
        """
        Name what the node waits for, once every ``timeout_s()`` of wall time it stays missing.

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
            if now - since >= CATCH_UP_AGAIN_S:
                self.catch_up_again()
            if now - since >= timeout and now - last_report[0] >= timeout:
                last_report[0] = now
                self.get_logger().error(f'{text} (waited {now - since:.0f} s of wall time)')
        self.create_timer(0.25, check, clock=STEADY_CLOCK)

    def subscribe_at_ticks(self, msg_type: type, topic: str,
                           callback: Callable[[int, Any], None]) -> None:
        """
        Subscribe ``callback(stamp_ns, message)`` to the messages stamped on a guidance tick.

        Raw subscription: the stamp is read from the bytes and only tick messages are
        deserialized (``ros_conversions.at_ticks``); ticks follow ``self.period_ns`` (ns).
        """
        self.subscription(msg_type, topic, at_ticks(msg_type, lambda: self.period_ns, callback),
                          INPUT_QOS, raw=True)

    def wind_down(self, executor: Executor, stop: StopRequest) -> None:
        """Act once the spin has ended normally; the default does nothing."""

    def close(self) -> None:
        """Act before the node is destroyed, however the run ended; the default does nothing."""


def run_node(name: str, factory: Callable[[], GraphNode], argv: list[str] | None = None) -> int:
    """Build the node with ``factory`` and spin it until Ctrl-C, SIGTERM or ``finish``."""
    return run_nodes(name, [factory], argv)


def run_nodes(name: str, factories: Iterable[Callable[[], GraphNode]],
              argv: list[str] | None = None) -> int:
    """
    Build a node with each factory, in order, and spin them all on one executor.

    One process: a composition, spun until Ctrl-C, SIGTERM or the first ``finish``; exit with
    the first non-zero exit code of a node, else 0. ``name`` names the process in error lines.

    Nodes of one process share its DDS participant, so Fast DDS hands a message from one to
    the other within the process (intraprocess delivery, no transport) and the executor runs
    the reader's callback in the same thread, after the writer's: no context switch.
    """
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopRequest()
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    nodes: list[GraphNode] = []
    code = 0
    try:
        for factory in factories:
            nodes.append(factory())
        executor = _Executor()
        for node in nodes:
            executor.add_node(node)
        while (all(node.exit_code is None for node in nodes) and not stop.count
               and rclpy.ok()):
            executor.spin_once(timeout_sec=0.1)
        for node in nodes:
            node.wind_down(executor, stop)
    except ConfigError as err:
        print(f'{name}: error: {err}', file=sys.stderr)
        code = EXIT_CONFIG_ERROR
    except ExternalShutdownException:
        code = 1
    finally:
        for node in nodes:
            node.close()
        failed = [node.exit_code for node in nodes if node.exit_code not in (None, 0)]
        code = failed[0] if failed else code
        for node in nodes:
            node.flush_publishers()
        if nodes:
            nodes[-1].get_logger().info(f'{time.process_time():.2f} s of CPU time')
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
