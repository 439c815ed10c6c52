"""Read a recorded bag back: decoded messages by topic, and the MCAP summary's counts.

Uses the ``mcap`` reader and ``mcap-ros2-support``'s decoder (the schemas in the file carry
the full message definitions, so no ROS install is needed to read a bag).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


@dataclass(frozen=True)
class Recorded:
    """One message: its log time (ns of sim time), channel schema name and decoded value."""

    log_time_ns: int
    type_name: str
    message: Any


def mcap_file(bag: Path) -> Path:
    """The MCAP file of a bag directory (or ``bag`` itself when it is one)."""
    bag = Path(bag)
    if bag.is_file():
        return bag
    files = sorted(bag.glob('*.mcap'))
    if not files:
        raise FileNotFoundError(f'{bag}: no .mcap file in it')
    return files[0]


def read_topics(bag: Path, wanted: Iterable[str] | None = None) -> dict[str, list[Recorded]]:
    """Decoded messages of the ``wanted`` topics (default: all), in log-time order."""
    by_topic: dict[str, list[Recorded]] = defaultdict(list)
    with mcap_file(bag).open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        selected = None if wanted is None else list(wanted)
        for schema, channel, message, decoded in reader.iter_decoded_messages(
                topics=selected, log_time_order=True):
            by_topic[channel.topic].append(Recorded(message.log_time, schema.name, decoded))
    return dict(by_topic)


def message_counts(bag: Path) -> dict[str, int]:
    """Messages per topic from the MCAP summary; raises ValueError if the file has none."""
    with mcap_file(bag).open('rb') as stream:
        summary = make_reader(stream).get_summary()
    if summary is None or summary.statistics is None:
        raise ValueError(f'{bag}: the MCAP file has no summary (was the recorder stopped?)')
    return {summary.channels[cid].topic: count
            for cid, count in summary.statistics.channel_message_counts.items()}


def stamp_s(message: Any) -> float:
    """The header stamp of a decoded message, in s."""
    return message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
