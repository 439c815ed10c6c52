"""
Publish known messages on every contract topic: ``publish_contract.py --count N ...``.

A helper process of the system tests. It creates one publisher per topic (RELIABLE,
TRANSIENT_LOCAL as the contract's publishers, history deep enough to hold all N messages),
waits until every publisher has ``--wait-subscribers`` matched subscriptions, publishes
message i of every topic (``contract_messages.make_message``, stamp START + i * PERIOD) for
i = 0..N-1 at ``--rate`` rounds per second (0: as fast as it can), then waits until every
subscriber acknowledged everything. Prints one line per phase; exit 0, or 1 on a timeout.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time

from quad_common import topics
import rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from support.contract_messages import make_message, PERIOD_NS, START_NS  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--count', type=int, required=True, help='messages per topic')
    parser.add_argument('--rate', type=float, default=0.0,
                        help='rounds (one message on every topic) per wall second; 0 = no pause')
    parser.add_argument('--start-ns', type=int, default=START_NS)
    parser.add_argument('--period-ns', type=int, default=PERIOD_NS)
    parser.add_argument('--topics', nargs='+', default=list(topics.TOPIC_TYPES))
    parser.add_argument('--wait-subscribers', type=int, default=1)
    parser.add_argument('--timeout', type=float, default=20.0, help='s per waiting phase')
    args = parser.parse_args()

    rclpy.init()
    node = rclpy.create_node('publish_contract')
    try:
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(args.count, 1),
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        messages = {name: [make_message(name, i, args.start_ns + i * args.period_ns)
                           for i in range(args.count)] for name in args.topics}
        publishers = {name: node.create_publisher(type(messages[name][0]), name, qos)
                      for name in args.topics if messages[name]}
        deadline = time.monotonic() + args.timeout
        while True:
            missing = [n for n, p in publishers.items()
                       if p.get_subscription_count() < args.wait_subscribers]
            if not missing:
                break
            if time.monotonic() > deadline:
                print(f'publish_contract: timeout: no subscriber on {missing}', flush=True)
                return 1
            time.sleep(0.01)
        print(f'publish_contract: matched {len(publishers)} topics', flush=True)
        started = time.monotonic()
        for i in range(args.count):
            if args.rate > 0:
                delay = started + i / args.rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            for name, publisher in publishers.items():
                publisher.publish(messages[name][i])
        published_s = time.monotonic() - started
        print(f'publish_contract: published {args.count} messages on each of '
              f'{len(publishers)} topics in {published_s:.3f} s', flush=True)
        for name, publisher in publishers.items():
            if not publisher.wait_for_all_acked(Duration(seconds=args.timeout)):
                print(f'publish_contract: timeout: {name} not acknowledged', flush=True)
                return 1
        print('publish_contract: all acknowledged', flush=True)
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
