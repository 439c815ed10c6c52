"""
``python -m mcap_bag.bag_summary BAG``: what a recorded mission did; whether the bag is whole.

Prints, from sim time only: the message count of every topic, whether the state stream
(``/quad/odometry``, every attitude step; ``/quad/pose`` in a bag without it) has a gap or
another stream lacks a message (the wrench: one per state; ``/clock``, ``/quad/pose`` and
``/quad/twist``, and ``/quad/ground_truth`` in a bag that has it (another plant may not
publish it): one per state stamped on a whole multiple of their own period, which their
stamps give; the guidance topics and ``/mission/status`` itself: one per guidance tick from
the first to the last ``/mission/status``), or the bag is cut (its recorder killed: counted
as far as readable, with what was lost); exit 1 if so: a lost message is never silent. Also
when each waypoint became active, when the mission completed and the final position.
``--wall-seconds`` adds the real-time factor of the run. ``--realtime`` (a real-time run,
where a node that was away for a while honestly leaves its ticks empty): a short stream is
listed with the sim-time spans it lacks, and fails the summary only if the state stream
itself has gaps.
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path
import sys

from mcap_bag.bag_reader import open_bag
from mcap_bag.bag_reading import read_topics, stamp_s
import numpy as np
from quad_common import topics


PER_STATE = (topics.WRENCH_COMMAND,)
SAMPLED = (topics.CLOCK, topics.POSE, topics.TWIST)
"""Streams at rates of their own: one message per state on a whole multiple of their period."""
SAMPLED_IF_PRESENT = (topics.GROUND_TRUTH,)
"""The same, checked only in a bag that holds the topic (our simulator always publishes it)."""
PER_TICK = (topics.MISSION_STATUS, topics.ACTIVE_WAYPOINT, topics.ATTITUDE_SETPOINT,
            topics.THRUST_SETPOINT, topics.SLIDING_SURFACE, topics.CONTROL_INPUT)


def tick_grid(status_stamps: np.ndarray) -> np.ndarray:
    """
    Return the guidance ticks (ns) from the first to the last ``/mission/status``.

    One sampling period T apart (T: the median spacing of the status stamps), so that a status lost
    on the way is a missing tick, not a shorter mission.
    """
    if status_stamps.size < 2:
        return status_stamps
    period = int(np.median(np.diff(status_stamps)))
    return np.arange(status_stamps[0], status_stamps[-1] + 1, period, dtype=np.int64)


def missing_spans(expected: np.ndarray, present: np.ndarray, step: int) -> list[tuple[int, int]]:
    """
    Return the runs of ``expected`` stamps (ns, sorted) absent from ``present``.

    Each run is (first, last).
    """
    absent = np.setdiff1d(expected, present)
    if absent.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(absent) > step) + 1
    return [(int(run[0]), int(run[-1])) for run in np.split(absent, breaks)]


def summarize(bag: Path, wall_seconds: float | None, realtime: bool = False) -> bool:
    """
    Print the summary of ``bag``; return True when the bag is whole.

    With ``realtime``, whole means the pose stream is present and has no gap; other streams'
    gaps are listed. A cut bag (its recorder killed: no summary) is counted as far as it is
    readable, with the reader's line saying what was lost, and is never whole.
    """
    opened = open_bag(bag)
    counts = opened.expected_counts
    if counts is None:
        counts = dict(Counter(message.topic for message in opened.messages()))
    sampled = SAMPLED + tuple(topic for topic in SAMPLED_IF_PRESENT if counts.get(topic))
    recorded = read_topics(bag, (topics.ODOMETRY,) + sampled
                           + (topics.ACTIVE_WAYPOINT, topics.MISSION_STATUS))
    state_topic = topics.ODOMETRY if recorded.get(topics.ODOMETRY) else topics.POSE
    states = recorded.get(state_topic, [])
    for problem in opened.problems:
        print(f'  BAG NOT WHOLE: {problem}')
    print(f'  {sum(counts.values())} messages on {len(counts)} topics'
          f"{' (the readable part)' if opened.expected_counts is None else ''}:")
    for topic in sorted(counts):
        print(f'    {topic}: {counts[topic]}')
    if not states:
        print(f'  no {topics.ODOMETRY} or {topics.POSE} in the bag')
        return False
    stamps = np.array([r.log_time_ns for r in states], dtype=np.int64)
    steps = np.diff(stamps)
    step = int(np.median(steps)) if steps.size else 0
    gaps = int(np.count_nonzero(steps != step))
    span = (stamps[-1] - stamps[0]) * 1e-9
    print(f'  {state_topic}: {len(states)} states over {span:.2f} s of sim time, '
          f"{'no gaps' if gaps == 0 else f'{gaps} GAPS'} (step {step / 1e6:g} ms)")
    ticks = tick_grid(np.unique(np.array(
        [r.log_time_ns for r in recorded.get(topics.MISSION_STATUS, [])], dtype=np.int64)))
    expected = {topic: stamps for topic in PER_STATE}
    expected.update({topic: ticks for topic in PER_TICK})
    for topic in sampled:
        own = np.array([r.log_time_ns for r in recorded.get(topic, [])], dtype=np.int64)
        period = int(np.median(np.diff(own))) if own.size > 1 else step
        expected[topic] = stamps[stamps % period == 0] if period > 0 else stamps
    short = {topic: (counts.get(topic, 0), len(n)) for topic, n in expected.items()
             if counts.get(topic, 0) != len(n)}
    over = [topic for topic, (got, n) in short.items() if got > n]
    needed = tuple(short) if realtime else tuple(over)   # read each stream's stamps once
    unread = tuple(t for t in needed if t not in recorded)
    held = {**recorded, **(read_topics(bag, unread) if unread else {})}
    for topic in over:
        records = held.get(topic, [])
        distinct = len({r.log_time_ns for r in records})
        if distinct == len(expected[topic]):   # every stamp once, some twice: not a loss
            print(f'  {topic}: {len(records) - distinct} stamps recorded twice (a restarted '
                  f'publisher served them again)')
            del short[topic]
    for topic, (got, n) in sorted(short.items()):
        what = ('tick' if topic in PER_TICK else 'state' if topic in PER_STATE
                else 'period of its own')
        print(f'  {topic}: {got} messages, expected {n} (one per {what}): MISSING MESSAGES')
    if realtime and short:
        for topic in sorted(short):
            base = expected[topic]
            present = np.array([r.log_time_ns for r in held.get(topic, [])], dtype=np.int64)
            spans = missing_spans(base, present, int(np.median(np.diff(base))))
            print(f'  {topic}: none from ' + ', '.join(
                f'{a / 1e9:.2f} to {b / 1e9:.2f} s' for a, b in spans)
                + ' (real time: a node was away)')
    previous = None
    for r in recorded.get(topics.ACTIVE_WAYPOINT, []):
        point = [r.message.point.x, r.message.point.y, r.message.point.z]
        if point != previous:
            print(f'  {point} active from {stamp_s(r.message):.2f} s')
            previous = point
    for r in recorded.get(topics.MISSION_STATUS, []):
        values = {kv.key: kv.value for s in r.message.status for kv in s.values}
        if values.get('complete') == 'true':
            print(f'  mission complete at {stamp_s(r.message):.2f} s')
            break
    last = states[-1].message.pose
    final = (last.pose if state_topic == topics.ODOMETRY else last).position
    print(f'  final position [{final.x:.3f}, {final.y:.3f}, {final.z:.3f}] m')
    if wall_seconds:
        print(f'  {wall_seconds:.2f} s wall time for the run: '
              f'{span / wall_seconds:.1f}x real time')
    return gaps == 0 and (realtime or not short) and not opened.problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='bag_summary',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('bag', type=Path, help='bag directory (or .mcap file)')
    parser.add_argument('--wall-seconds', type=float, default=None,
                        help='wall time the run took, for the real-time factor')
    parser.add_argument('--realtime', action='store_true',
                        help='a real-time run: list the spans a stream lacks, do not fail on them')
    args = parser.parse_args(argv)
    try:
        whole = summarize(args.bag, args.wall_seconds, args.realtime)
    except (OSError, ValueError) as err:
        print(f'bag_summary: error: {err}', file=sys.stderr)
        return 2
    return 0 if whole else 1


if __name__ == '__main__':
    sys.exit(main())
