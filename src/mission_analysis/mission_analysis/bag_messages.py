"""
The node graph's bag as numpy arrays, by topic of the contract (no rclpy).

Read through :mod:`mcap_bag.bag_reader`, which reads a whole bag and, from a truncated or
damaged one (a recorder killed before it wrote the summary), everything up to the first
unreadable part. Each message's CDR bytes are decoded with ``mcap-ros2-support``'s decoder,
built from the message definition of that type (:func:`mcap_bag.bag_reading.decoder`), so
the same code serves whole and cut bags.
Times are the header stamps: integer ns of sim time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap_bag.bag_reader import open_bag
from mcap_bag.bag_reading import decoder
import numpy as np
from quad_common import topics

WANTED = (topics.ODOMETRY, topics.GROUND_TRUTH, topics.POSE, topics.TWIST, topics.WIND,
          topics.ACTIVE_WAYPOINT, topics.MISSION_STATUS, topics.ATTITUDE_SETPOINT,
          topics.THRUST_SETPOINT, topics.SLIDING_SURFACE, topics.CONTROL_INPUT)


@dataclass
class TopicArrays:
    """One topic's stamps (ns) and values (rows), in stamp order."""

    t_ns: np.ndarray
    values: np.ndarray


@dataclass
class BagArrays:
    """The topics the analysis needs, plus what could not be read (one line each)."""

    path: Path
    by_topic: dict[str, TopicArrays]
    status_known: bool                 # the bag holds /mission/status messages
    complete_ns: int | None            # stamp of the first status saying complete
    problems: list[str] = field(default_factory=list)


def _stamp_ns(message: Any) -> int:
    stamp = message.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _xyz(v: Any) -> list[float]:
    return [float(v.x), float(v.y), float(v.z)]


def _row(topic: str, message: Any) -> list[float]:
    """Return the numbers the analysis uses from one decoded message of ``topic``."""
    if topic == topics.POSE:
        q = message.pose.orientation
        return _xyz(message.pose.position) + [float(q.x), float(q.y), float(q.z), float(q.w)]
    if topic in (topics.ODOMETRY, topics.GROUND_TRUTH):
        # position, orientation, velocity in base_link (REP-105)
        q = message.pose.pose.orientation
        return (_xyz(message.pose.pose.position) + [float(q.x), float(q.y), float(q.z),
                                                    float(q.w)]
                + _xyz(message.twist.twist.linear))
    if topic == topics.TWIST:
        return _xyz(message.twist.linear)          # velocity in world (m/s)
    if topic == topics.ACTIVE_WAYPOINT:
        return _xyz(message.point)
    if topic == topics.ATTITUDE_SETPOINT:
        q = message.quaternion
        return [float(q.x), float(q.y), float(q.z), float(q.w)]
    return _xyz(message.vector)                    # wind, thrust, s_k, u_k


def _is_complete(message: Any) -> bool:
    return any(kv.key == 'complete' and kv.value == 'true'
               for status in message.status for kv in status.values)


def read_bag_arrays(bag: str | Path) -> BagArrays:
    """
    Decode the analysis topics of a bag directory (or its .mcap file).

    Raises :class:`mcap_bag.bag_format.BagFormatError` (one line) when the path is not a bag.
    A damaged or truncated file gives what was readable; :attr:`BagArrays.problems` says what
    was lost. A message that cannot be decoded ends the reading of that topic, with a line.
    """
    opened = open_bag(bag)
    rows: dict[str, list[tuple[int, list[float]]]] = {t: [] for t in WANTED}
    problems: list[str] = []
    broken: set[str] = set()
    status_known = False
    complete_ns: int | None = None
    for item in opened.messages(WANTED):
        if item.topic in broken:
            continue
        expected = topics.TOPIC_TYPES[item.topic]
        if item.type_name != expected:
            problems.append(f'{item.topic}: type {item.type_name}, expected {expected}: '
                            f'topic ignored')
            broken.add(item.topic)
            continue
        try:
            message = decoder(expected)(item.data)
            stamp = _stamp_ns(message)
        except Exception as err:    # a corrupt record: keep what came before it, say so
            problems.append(f'{item.topic}: message at log time {item.log_time_ns / 1e9:.3f} s '
                            f'cannot be decoded ({type(err).__name__}); the rest of the '
                            f'topic is ignored')
            broken.add(item.topic)
            continue
        if item.topic == topics.MISSION_STATUS:
            status_known = True
            if complete_ns is None and _is_complete(message):
                complete_ns = stamp
            continue
        rows[item.topic].append((stamp, _row(item.topic, message)))
    problems[:0] = opened.problems
    by_topic = {}
    for topic, items in rows.items():
        items.sort(key=lambda pair: pair[0])
        width = {topics.ODOMETRY: 10, topics.GROUND_TRUTH: 10, topics.POSE: 7,
                 topics.ATTITUDE_SETPOINT: 4}.get(topic, 3)
        by_topic[topic] = TopicArrays(
            np.array([s for s, _ in items], dtype=np.int64),
            np.array([v for _, v in items], dtype=float).reshape(-1, width))
    return BagArrays(Path(bag), by_topic, status_known, complete_ns, problems)
