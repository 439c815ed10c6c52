"""
Write a rosbag2-compatible MCAP bag directory from serialized messages (no rclpy).

The recorder node hands each message's CDR bytes and log time to :class:`BagWriter`; the
layout is :mod:`mcap_bag.bag_format`'s. ``metadata.yaml`` is written when the bag is created
and again whenever a topic is added, so a directory left by a crash is still recognisably a bag
with the right topic list; :meth:`BagWriter.close` writes the MCAP summary and index and the
final ``metadata.yaml`` with the counts, times and durations.

Loss window: messages are buffered in the open chunk until its uncompressed records (each
message's data plus :data:`MESSAGE_RECORD_OVERHEAD` bytes) exceed ``chunk_size``; then it is
compressed and written. A crash (SIGKILL, power loss) loses that open chunk: at most
``chunk_size`` bytes of message records. Completed chunks are written straight to the file (no
further user-space buffering), so they survive a crash and can be read back by the replay.
After a failed write (disk full) :meth:`BagWriter.abandon` leaves the file as it is: a cut bag,
read like a crashed one.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import shutil
from typing import Any, Iterable, Mapping

from mcap.writer import CompressionType, Writer
from mcap_bag import bag_format as fmt

DEFAULT_CHUNK_SIZE = 256 * 1024      # bytes of uncompressed records per chunk
CHUNK_COMPRESSION = 'zstd'           # read by rosbag2 (mcap_vendor), Foxglove, rosbags, mcap
LIBRARY = 'mcap_bag mcap_recorder 0.1.0'
MESSAGE_RECORD_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8
"""Bytes of an MCAP message record besides the data: opcode, record length, channel id,
sequence, log time, publish time. ``chunk_size`` counts these records."""


class BagWriteError(OSError):
    """The bag directory or its files cannot be created or written; one-line message."""


class _DirectFile:
    """
    A write-only binary file without user-space buffering, for the MCAP writer.

    The writer hands it whole records (a chunk with its message indexes at a time), so
    unbuffered writes cost nothing and a completed chunk is in the kernel's hands at once.
    """

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._position = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
            self._position += written
        return len(data)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


@dataclass
class _Channel:
    channel_id: int
    topic: fmt.TopicSummary
    sequence: int = 0


class BagWriter:
    """
    One bag directory being written: ``create()``, ``add_topic()``, ``write()``, ``close()``.

    ``bag_dir`` must not exist yet (its parent directories are created). ``chunk_size`` is the
    uncompressed size in bytes at which a chunk is compressed (zstd) and written.
    """

    def __init__(self, bag_dir: str | Path, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 library: str = LIBRARY, custom_data: Mapping[str, str] | None = None) -> None:
        if chunk_size < 1:
            raise ValueError(f'chunk_size: expected a positive number of bytes, got {chunk_size}')
        self.bag_dir = Path(bag_dir)
        self.chunk_size = int(chunk_size)
        self.library = library
        self.file_name = fmt.storage_file_name(self.bag_dir)
        self.summary = fmt.BagSummary(self.file_name, custom_data=dict(custom_data or {}))
        self._channels: dict[str, _Channel] = {}
        self._schemas: dict[str, int] = {}
        self._file: _DirectFile | None = None
        self._writer: Writer | None = None

    @property
    def mcap_path(self) -> Path:
        return self.bag_dir / self.file_name

    @property
    def is_open(self) -> bool:
        return self._writer is not None

    def create(self) -> None:
        """Create the directory, the initial metadata.yaml and the MCAP file's header."""
        if self.bag_dir.exists():
            raise BagWriteError(f'{self.bag_dir} exists already (a bag is never overwritten)')
        created = False
        try:
            self.bag_dir.mkdir(parents=True)
            created = True
            fmt.write_metadata(self.bag_dir, self.summary)
            self._file = _DirectFile(self.mcap_path)
        except OSError as err:
            if created:  # nothing recorded yet: leave no half-made bag that blocks a rerun
                shutil.rmtree(self.bag_dir, ignore_errors=True)
            raise BagWriteError(f'{self.bag_dir}: cannot create the bag '
                                f'({err.strerror or err})') from None
        self._writer = Writer(self._file, chunk_size=self.chunk_size,
                              compression=CompressionType.ZSTD)
        self._writer.start(profile=fmt.MCAP_PROFILE, library=self.library)

    def has_topic(self, name: str) -> bool:
        return name in self._channels

    def add_topic(self, name: str, type_name: str,
                  offered_qos_profiles: Iterable[Mapping[str, Any]] = ()) -> None:
        """Register a topic: its schema (once per type) and channel; rewrite metadata.yaml."""
        if self._writer is None:
            raise BagWriteError('the bag is not open')
        if name in self._channels:
            raise ValueError(f'topic {name} is in the bag already')
        type_name = fmt.full_type_name(type_name)
        schema_id = self._schemas.get(type_name)
        if schema_id is None:
            schema_id = self._writer.register_schema(
                name=type_name, encoding=fmt.SCHEMA_ENCODING,
                data=fmt.message_definition(type_name).encode('utf-8'))
            self._schemas[type_name] = schema_id
        topic = fmt.TopicSummary(name, type_name,
                                 offered_qos_profiles=[dict(p) for p in offered_qos_profiles],
                                 type_description_hash=fmt.type_description_hash(type_name))
        channel_id = self._writer.register_channel(
            topic=name, message_encoding=fmt.SERIALIZATION_FORMAT, schema_id=schema_id,
            metadata={fmt.CHANNEL_QOS_KEY: fmt.serialize_qos_profiles(topic.offered_qos_profiles),
                      fmt.CHANNEL_HASH_KEY: topic.type_description_hash})
        self._channels[name] = _Channel(channel_id, topic)
        self.summary.topics.append(topic)
        self._write_metadata()

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Append one serialized message; log time = publish time = ``log_time_ns``."""
        channel = self._channels[topic]
        log_time_ns = int(log_time_ns)
        self._writer.add_message(channel_id=channel.channel_id, log_time=log_time_ns,
                                 data=data, publish_time=log_time_ns,
                                 sequence=channel.sequence)
        channel.sequence += 1
        channel.topic.message_count += 1
        summary = self.summary
        if summary.start_ns is None:
            summary.start_ns = summary.end_ns = log_time_ns
        elif log_time_ns < summary.start_ns:
            summary.start_ns = log_time_ns
        elif log_time_ns > summary.end_ns:
            summary.end_ns = log_time_ns

    def counts(self) -> dict[str, int]:
        """Messages written per topic, in the order the topics were added."""
        return {t.name: t.message_count for t in self.summary.topics}

    def close(self) -> None:
        """
        Finish the MCAP file and write the final metadata.yaml.

        Writes the last chunk, the rosbag2 metadata record, summary, index and footer. Safe to
        call twice.
        """
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        try:
            writer.add_metadata(fmt.MCAP_METADATA_NAME,
                                {fmt.MCAP_METADATA_KEY: fmt.serialized_metadata(self.summary)})
            writer.finish()
        finally:
            self._file.close()
        self._write_metadata()

    def abandon(self) -> None:
        """
        Close the file as it is, without a summary.

        For use after a write failed: the completed chunks stay readable, as after a crash;
        metadata.yaml keeps its topic list.
        """
        self._writer = None
        if self._file is not None:
            self._file.close()

    def _write_metadata(self) -> None:
        try:
            fmt.write_metadata(self.bag_dir, self.summary)
        except OSError as err:
            raise BagWriteError(f'{self.bag_dir}: cannot write metadata.yaml '
                                f'({err.strerror or err})') from None
