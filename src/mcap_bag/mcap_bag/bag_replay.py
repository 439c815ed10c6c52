"""
Replay a bag on its topics, at its recorded timing (scaled).

Usage: ``bag_replay BAG [--rate R] [--topics T ...] [--wait-for-subscribers N]
[--start-delay S]``.

BAG is a bag directory (``metadata.yaml`` and .mcap files, as ``mcap_recorder`` or
``ros2 bag record -s mcap`` writes it) or one .mcap file. Each message's recorded CDR bytes are
published unchanged on its topic with its type, at the wall time its log time gives, scaled by
1/R (R = 2 plays twice as fast). Publishers use the contract's QoS: LATCHED_QOS for
/waypoints/path and /waypoints/active, STREAM_QOS for everything else.

/clock: when the bag holds /clock and it is replayed (no --topics, or --topics names it), it is
published as recorded. Otherwise a rosgraph_msgs/Clock is synthesized from the log times (one
before each message whose log time is later than the last clock published), so nodes and tools
with ``use_sim_time`` (``ros2 topic echo``, RViz, Foxglove) follow the replay.

``--wait-for-subscribers N`` waits (at most ``--wait-timeout`` s) until the publisher of every
replayed bag topic has N matched subscriptions; the synthesized /clock is not waited for.
At the end it prints the messages published per topic and exits 0. Bad input (no such bag, not
a bag, a topic not in the bag, R <= 0) is one line on stderr and exit 2. A truncated or damaged
bag is replayed as far as it is readable, with one line saying what was lost; exit 1 only when
nothing could be read.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from typing import NoReturn

from builtin_interfaces.msg import Time
from mcap_bag import bag_format as fmt
from mcap_bag.bag_reader import Bag, open_bag
from quad_common import topics
from quad_common.ros_qos import LATCHED_QOS, STREAM_QOS
import rclpy
from rclpy.duration import Duration
from rclpy.publisher import Publisher
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock

PROG = 'bag_replay'
POLL_S = 0.02             # wall s between subscription-count checks
ACK_TIMEOUT_S = 5.0       # wall s to wait for reliable delivery at the end
LATCHED = frozenset(topics.LATCHED_TOPICS | {topics.ACTIVE_WAYPOINT})


class _OneLineParser(argparse.ArgumentParser):
    """argparse whose errors are one line (``bag_replay: error: ...``) and exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f'{self.prog}: error: {message}\n')


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = _OneLineParser(prog=PROG, description=__doc__.strip().splitlines()[0])
    parser.add_argument('bag', metavar='BAG', help='bag directory or .mcap file')
    parser.add_argument('--rate', type=float, default=1.0, metavar='R',
                        help='playback speed factor (> 0; 2 = twice as fast); default 1')
    parser.add_argument('--topics', nargs='+', metavar='T', default=None,
                        help='replay only these topics (default: all in the bag)')
    parser.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                        help='before starting, wait until every replayed topic has N matched '
                             'subscriptions; default 0 (do not wait)')
    parser.add_argument('--wait-timeout', type=float, default=30.0, metavar='S',
                        help='wall seconds --wait-for-subscribers waits at most; default 30')
    parser.add_argument('--start-delay', type=float, default=0.0, metavar='S',
                        help='wall seconds to wait before the first message; default 0')
    args = parser.parse_args(argv)
    if not math.isfinite(args.rate) or args.rate <= 0.0:
        parser.error(f'--rate: expected a finite number > 0, got {args.rate:g}')
    if args.wait_for_subscribers < 0:
        parser.error(f'--wait-for-subscribers: expected an integer >= 0, '
                     f'got {args.wait_for_subscribers}')
    if not math.isfinite(args.wait_timeout) or args.wait_timeout <= 0.0:
        parser.error(f'--wait-timeout: expected a finite number of seconds > 0, '
                     f'got {args.wait_timeout:g}')
    if not math.isfinite(args.start_delay) or args.start_delay < 0.0:
        parser.error(f'--start-delay: expected a finite number of seconds >= 0, '
                     f'got {args.start_delay:g}')
    return args


def _fail(message: str) -> int:
    print(f'{PROG}: error: {message}', file=sys.stderr)
    return 2


def _select(bag: Bag, wanted: list[str] | None) -> list[str]:
    """Return the topics to replay, or raise ValueError naming the first one not in the bag."""
    if wanted is None:
        return list(bag.topics)
    selected = []
    for name in wanted:
        name = name if name.startswith('/') else '/' + name
        if name not in bag.topics:
            held = ', '.join(bag.topics) or 'no topics'
            raise ValueError(f'--topics: {name} is not in the bag (it holds {held})')
        if name not in selected:
            selected.append(name)
    return selected


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    args = parse_args(remove_ros_args(argv)[1:])
    try:
        bag = open_bag(args.bag)
    except fmt.BagFormatError as err:
        return _fail(f'BAG: {err}')
    try:
        selected = _select(bag, args.topics)
    except ValueError as err:
        return _fail(str(err))
    classes = {}
    for name in selected:
        try:
            classes[name] = fmt.message_class(bag.topics[name])
        except fmt.BagFormatError as err:
            return _fail(f'{name}: {err}')
    return _replay(argv, args, bag, selected, classes)


def _replay(argv: list[str], args: argparse.Namespace, bag: Bag, selected: list[str],
            classes: dict[str, type]) -> int:
    # SIGINT and SIGTERM both stop the replay here (rclpy's handlers would shut the context
    # down under the publishers); what was published so far is still reported.
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    node = None
    counts = {name: 0 for name in selected}
    clock_count = 0
    synthesize_clock = topics.CLOCK not in selected
    try:
        node = rclpy.create_node(PROG)
        publishers = {name: node.create_publisher(
            classes[name], name, LATCHED_QOS if name in LATCHED else STREAM_QOS)
            for name in selected}
        clock_publisher = (node.create_publisher(Clock, topics.CLOCK, STREAM_QOS)
                           if synthesize_clock else None)
        if args.wait_for_subscribers and not _wait_for_subscribers(
                publishers, args.wait_for_subscribers, args.wait_timeout):
            return 1
        if args.start_delay:
            time.sleep(args.start_delay)
        start_wall = time.monotonic_ns()
        first_log_ns = None
        last_clock_ns = None
        for message in bag.messages(selected):
            if first_log_ns is None:
                first_log_ns = message.log_time_ns
            target = start_wall + int((message.log_time_ns - first_log_ns) / args.rate)
            delay = target - time.monotonic_ns()
            if delay > 0:
                time.sleep(delay / 1e9)
            if clock_publisher is not None and (last_clock_ns is None
                                                or message.log_time_ns > last_clock_ns):
                last_clock_ns = message.log_time_ns
                sec, nanosec = divmod(last_clock_ns, 1_000_000_000)
                clock_publisher.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))
                clock_count += 1
            publishers[message.topic].publish(message.data)
            counts[message.topic] += 1
        all_publishers = list(publishers.values())
        if clock_publisher is not None:
            all_publishers.append(clock_publisher)
        ack_deadline = time.monotonic() + ACK_TIMEOUT_S
        for publisher in all_publishers:
            left = max(ack_deadline - time.monotonic(), 0.0)
            if not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                print(f'{PROG}: warning: {publisher.topic_name}: not every subscriber '
                      f'acknowledged the last messages within {ACK_TIMEOUT_S:g} s',
                      file=sys.stderr)
    except KeyboardInterrupt:
        print(f'{PROG}: interrupted', file=sys.stderr)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    total = sum(counts.values())
    print(f'{PROG}: published {total} messages from {bag.path} (rate {args.rate:g}):')
    for name, count in counts.items():
        print(f'  {name}: {count}')
    if synthesize_clock:
        print(f'  {topics.CLOCK} (synthesized from log times): {clock_count}')
    for problem in bag.problems:
        print(f'{PROG}: warning: {problem}', file=sys.stderr)
    return 1 if bag.problems and total == 0 else 0


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _wait_for_subscribers(publishers: dict[str, Publisher], wanted: int,
                          timeout_s: float) -> bool:
    """Wait until each publisher has ``wanted`` matched subscriptions; say which did not."""
    deadline = time.monotonic() + timeout_s
    while True:
        missing = [name for name, publisher in publishers.items()
                   if publisher.get_subscription_count() < wanted]
        if not missing:
            return True
        if time.monotonic() >= deadline:
            print(f'{PROG}: error: --wait-for-subscribers {wanted}: after {timeout_s:g} s, '
                  f"fewer than {wanted} subscriber(s) on {', '.join(missing)}", file=sys.stderr)
            return False
        time.sleep(POLL_S)


if __name__ == '__main__':
    sys.exit(main())
