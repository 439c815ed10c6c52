"""
Read a recorded bag back decoded: messages by topic, and the MCAP summary's counts.

Files are found and read by :mod:`mcap_bag.bag_reader` (tolerant of a truncated bag); each
message's CDR bytes are decoded by ``mcap-ros2-support``'s decoder, built from the full
message definition of its type (:func:`mcap_bag.bag_format.message_definition`), so no
ROS install is needed to read a bag.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Iterable

from mcap.records import Schema
from mcap_bag import bag_format as fmt
from mcap_bag.bag_reader import open_bag
from mcap_ros2.decoder import DecoderFactory


@dataclass(frozen=True)
class Recorded:
    """One message: its log time (ns of sim time), type name and decoded value."""

    log_time_ns: int
    type_name: str
    message: Any


@lru_cache(maxsize=None)
def decoder(type_name: str) -> Callable[[bytes], Any]:
    """Return a CDR decoder for ``type_name`` (``pkg/msg/Type``), from its full definition."""
    schema = Schema(id=1, name=type_name, encoding=fmt.SCHEMA_ENCODING,
                    data=fmt.message_definition(type_name).encode('utf-8'))
    return DecoderFactory().decoder_for(fmt.SERIALIZATION_FORMAT, schema)


def read_topics(bag: Path, wanted: Iterable[str] | None = None) -> dict[str, list[Recorded]]:
    """Decode the messages of the ``wanted`` topics (default: all), in log-time order."""
    by_topic: dict[str, list[Recorded]] = defaultdict(list)
    for item in open_bag(bag).messages(None if wanted is None else list(wanted)):
        by_topic[item.topic].append(
            Recorded(item.log_time_ns, item.type_name, decoder(item.type_name)(item.data)))
    return dict(by_topic)


def message_counts(bag: Path) -> dict[str, int]:
    """Messages per topic from the MCAP summary; raises ValueError if the file has none."""
    counts = open_bag(bag).expected_counts
    if counts is None:
        raise ValueError(f'{bag}: the MCAP file has no summary (was the recorder stopped?)')
    return counts


def stamp_s(message: Any) -> float:
    """Return the header stamp of a decoded message, in s."""
    return message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
