"""
Read the messages of a bag directory (or one .mcap file), chunk by chunk (no rclpy).

The replay uses this core. :func:`open_bag` checks that the path is a bag and lists its
topics; :meth:`Bag.messages` yields each message's topic, type, log time and CDR bytes. A
truncated or damaged MCAP file (a recorder killed before it wrote the summary, a cut copy, a
corrupt chunk) is read as far as it is readable; :attr:`Bag.problems` then says, one line per
file, what could not be read.

The chunks are the unit of reading, each checked against its CRC. A file whose summary holds
(its CRC matches) is read through the summary's chunk index: a damaged chunk costs its own
messages only, and the summary's counts say how many were lost. A file without a summary
(the writer did not finish) or with a damaged one is read record by record from the start, up
to the first incomplete or damaged record.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import io
from pathlib import Path
import struct
from typing import Iterable, Iterator
import zlib

from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, DataEnd, Message, Schema
from mcap.stream_reader import breakup_chunk, StreamReader
from mcap.summary import Summary
from mcap_bag import bag_format as fmt

MCAP_MAGIC = b'\x89MCAP0\r\n'
_FOOTER = struct.Struct('<BQQQI')   # opcode, length, summary start, offset start, summary CRC
_FOOTER_OPCODE, _FOOTER_LENGTH = 0x02, 20


@dataclass(frozen=True)
class BagMessage:
    topic: str
    type_name: str         # pkg/msg/Type
    log_time_ns: int
    data: bytes            # CDR, with its encapsulation header


@dataclass
class _File:
    path: Path
    summary: Summary | None = None       # a summary whose CRC holds, with a chunk index
    summary_damaged: bool = False        # there was one, but its CRC does not match
    topics: dict[str, str] = field(default_factory=dict)    # topic -> type
    counts: dict[str, int] | None = None                    # from the summary's statistics


@dataclass
class Bag:
    """An opened bag: its storage files and topics (name -> type, in first-seen order)."""

    path: Path
    files: list[_File]
    topics: dict[str, str]
    expected_counts: dict[str, int] | None      # per topic, when the files' summaries say
    problems: list[str] = field(default_factory=list)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """
        Return the messages of ``topics`` (all when None): file by file.

        Chunk by chunk in file order, each chunk's messages in log-time order (a recorder's chunks
        follow each other in time, so this is log-time order up to the messages that arrived late
        at a chunk boundary; each topic's messages are in the order they were recorded).

        What a file does not yield (a damaged chunk, the cut end of a truncated file) is
        said in one line appended to :attr:`problems`.
        """
        wanted = set(self.topics if topics is None else topics)
        for bag_file in self.files:
            if bag_file.summary is not None:
                yield from _read_indexed(bag_file, wanted, self.problems)
            else:
                yield from _read_records(bag_file, wanted, self.problems)


class _Tracker:
    """Counts what a file yielded, for the problem line."""

    def __init__(self) -> None:
        self.count = 0
        self.last_ns: int | None = None

    def note(self, message: BagMessage) -> BagMessage:
        self.count += 1
        self.last_ns = message.log_time_ns
        return message

    def describe(self) -> str:
        if not self.count:
            return 'no message could be read from it'
        return (f'read {self.count} messages up to log time '
                f'{self.last_ns / 1e9:.9f} s; what was recorded after that is lost')


def _decode(records: Iterable[object], schemas: dict[int, Schema],
            channels: dict[int, Channel], wanted: set[str]) -> list[BagMessage]:
    """
    Return the wanted messages among ``records`` (a chunk's content, or one record).

    In log-time order; schema and channel records among them are noted. McapError for a message
    whose channel or schema is unknown.
    """
    messages = []
    for record in records:
        if isinstance(record, Message):
            messages.append(record)
        else:
            _note_definition(record, schemas, channels)
    messages.sort(key=lambda m: m.log_time)
    batch = []
    for message in messages:
        channel = channels.get(message.channel_id)
        if channel is None:
            raise McapError(f'message on unknown channel {message.channel_id}')
        if channel.topic in wanted:
            batch.append(BagMessage(channel.topic,
                                    _type_name(schemas.get(channel.schema_id), channel),
                                    message.log_time, bytes(message.data)))
    return batch


def _read_indexed(bag_file: _File, wanted: set[str],
                  problems: list[str]) -> Iterator[BagMessage]:
    """Every chunk the summary indexes, in file order; a damaged one is skipped and said."""
    summary, tracker = bag_file.summary, _Tracker()
    schemas, channels = dict(summary.schemas), dict(summary.channels)
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    damaged = []                   # (chunk index, why)
    limit = max(bag_file.path.stat().st_size, 1)
    with bag_file.path.open('rb') as stream:
        for index in chunks:
            try:
                stream.seek(index.chunk_start_offset)
                record = next(StreamReader(stream, skip_magic=True, emit_chunks=True,
                                           record_size_limit=limit).records)
                if not isinstance(record, Chunk):
                    raise McapError(f'no chunk at byte {index.chunk_start_offset}')
                batch = _decode(breakup_chunk(record, validate_crc=True), schemas, channels,
                                wanted)
            except Exception as err:   # any damage: this chunk is lost, the next may not be
                damaged.append((index, err))
                continue
            for message in batch:
                yield tracker.note(message)
    expected = sum(n for t, n in (bag_file.counts or {}).items() if t in wanted)
    if not damaged and tracker.count >= expected:
        return
    where = ''
    if damaged:
        first, last = damaged[0][0], damaged[-1][0]
        where = (f' {len(damaged)} of {len(chunks)} chunks unreadable '
                 f'({_reason(damaged[0][1])}), log time {first.message_start_time / 1e9:.3f} '
                 f'to {last.message_end_time / 1e9:.3f} s;')
    problems.append(f'{bag_file.path}: damaged:{where} read {tracker.count} messages, '
                    f'{max(expected - tracker.count, 0)} of {expected} messages lost')


def _read_records(bag_file: _File, wanted: set[str],
                  problems: list[str]) -> Iterator[BagMessage]:
    """
    Read a file whose writer did not finish (no summary) or whose summary is damaged.

    Its records in file order, up to the first incomplete or damaged one or the data's end.
    """
    tracker, good_until = _Tracker(), 0
    size = bag_file.path.stat().st_size
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    summary = 'summary damaged' if bag_file.summary_damaged else 'no summary'
    try:
        with bag_file.path.open('rb') as stream:
            for record in StreamReader(stream, emit_chunks=True, validate_crcs=True,
                                       record_size_limit=max(size, 1)).records:
                if isinstance(record, DataEnd):   # the rest is the summary: no messages
                    break
                inner = (breakup_chunk(record, validate_crc=True) if isinstance(record, Chunk)
                         else [record])
                for message in _decode(inner, schemas, channels, wanted):
                    yield tracker.note(message)
                good_until = stream.tell()
    except Exception as err:       # the end of what is readable
        if isinstance(err, EndOfFile) and good_until == size:   # ends between two records
            where = (f'the file ends after {size} bytes (its writer did not finish: killed '
                     f'or crashed)')
        else:
            where = f'truncated or damaged after byte {good_until} of {size} ({_reason(err)})'
        problems.append(f'{bag_file.path}: {summary}, {where}: {tracker.describe()}')
        return
    if bag_file.summary_damaged:
        problems.append(f'{bag_file.path}: {summary} (CRC mismatch): read {tracker.count} '
                        f'messages from the data section; how many were recorded is unknown')


def _note_definition(record: object, schemas: dict, channels: dict) -> None:
    if isinstance(record, Schema):
        schemas[record.id] = record
    elif isinstance(record, Channel):
        channels[record.id] = record


def _reason(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return f'{type(err).__name__}: {text[0]}' if text else type(err).__name__


def _type_name(schema: Schema | None, channel: Channel) -> str:
    if schema is None or not schema.name:
        raise McapError(f'channel {channel.topic} has no schema (message type unknown)')
    return fmt.full_type_name(schema.name)


def _check_mcap(path: Path) -> None:
    try:
        with path.open('rb') as stream:
            magic = stream.read(len(MCAP_MAGIC))
    except OSError as err:
        raise fmt.BagFormatError(f'{path}: cannot read ({err.strerror or err})') from None
    if magic != MCAP_MAGIC:
        raise fmt.BagFormatError(f'{path}: not an MCAP file (bad magic bytes)')


def _checked_summary(path: Path) -> tuple[Summary | None, bool]:
    """
    Return the file's summary with a chunk index, if its CRC (in the footer) matches.

    And whether the file had a summary that failed that check.
    """
    try:
        with path.open('rb') as stream:
            summary = make_reader(stream).get_summary()
            if summary is None or not summary.chunk_indexes:
                return None, False
            footer_at = stream.seek(-(_FOOTER.size + len(MCAP_MAGIC)), io.SEEK_END)
            opcode, length, start, offset_start, crc = _FOOTER.unpack(
                stream.read(_FOOTER.size))
            if (opcode, length) != (_FOOTER_OPCODE, _FOOTER_LENGTH) or not 0 < start < footer_at:
                return None, True
            if crc == 0:               # the writer left the CRC out: nothing to check
                return summary, False
            stream.seek(start)
            computed = zlib.crc32(stream.read(footer_at - start))
            computed = zlib.crc32(_FOOTER.pack(opcode, length, start, offset_start, 0)[:-4],
                                  computed)
    except Exception:              # cut or unreadable at the end: no summary
        return None, False
    return (summary, False) if computed == crc else (None, True)


def _inspect(path: Path) -> _File:
    """Topics and counts of one MCAP file, from its summary or, without one, a scan."""
    _check_mcap(path)
    bag_file = _File(path)
    summary, bag_file.summary_damaged = _checked_summary(path)
    if summary is not None:
        bag_file.summary = summary
        for channel in sorted(summary.channels.values(), key=lambda c: c.id):
            schema = summary.schemas.get(channel.schema_id)
            if schema is not None and schema.name:
                bag_file.topics[channel.topic] = fmt.full_type_name(schema.name)
        if summary.statistics is not None:
            by_id = summary.statistics.channel_message_counts
            bag_file.counts = {summary.channels[cid].topic: n for cid, n in by_id.items()
                               if cid in summary.channels}
        return bag_file
    schemas: dict[int, str] = {}
    channel_schemas: dict[str, int] = {}
    try:
        with path.open('rb') as stream:
            for record in StreamReader(stream, record_size_limit=max(path.stat().st_size, 1),
                                       validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channel_schemas.setdefault(record.topic, record.schema_id)
                elif isinstance(record, DataEnd):
                    break
    except Exception:              # stop at the end of what is readable
        pass
    bag_file.topics = {topic: fmt.full_type_name(schemas[sid])
                       for topic, sid in channel_schemas.items() if sid in schemas}
    return bag_file


def open_bag(path: str | Path) -> Bag:
    """
    Open a bag directory (``metadata.yaml`` + .mcap files) or a single .mcap file.

    Raise :class:`mcap_bag.bag_format.BagFormatError` (one-line message) when the path does not
    exist or is not such a bag.
    """
    path = Path(path)
    if not path.exists():
        raise fmt.BagFormatError(f'{path}: no such file or directory')
    info = None
    if path.is_dir() and (path / fmt.METADATA_FILE).exists():
        info = fmt.read_metadata(path)
    opened = [_inspect(f) for f in (_storage_files(path, info) if path.is_dir() else [path])]
    topics: dict[str, str] = {}
    for bag_file in opened:
        for topic, type_name in bag_file.topics.items():
            topics.setdefault(topic, type_name)
    # metadata.yaml lists topics whose channel a crash kept out of the readable part; an
    # entry it does not spell as rosbag2 does is left out (the files are the authority).
    for topic, type_name in _metadata_topics(info):
        topics.setdefault(topic, type_name)
    expected = None
    if all(f.counts is not None for f in opened):
        expected = {}
        for bag_file in opened:
            for topic, count in bag_file.counts.items():
                expected[topic] = expected.get(topic, 0) + count
    return Bag(path, opened, topics, expected)


def _metadata_topics(info: dict | None) -> Iterator[tuple[str, str]]:
    """(name, pkg/msg/Type) of each well-formed topic entry of a metadata.yaml mapping."""
    entries = (info or {}).get('topics_with_message_count')
    for entry in entries if isinstance(entries, list) else []:
        meta = entry.get('topic_metadata') if isinstance(entry, dict) else None
        if not isinstance(meta, dict):
            continue
        name, type_name = meta.get('name'), meta.get('type')
        if isinstance(name, str) and name and isinstance(type_name, str):
            try:
                yield name, fmt.full_type_name(type_name)
            except fmt.BagFormatError:
                pass


def _storage_files(bag_dir: Path, info: dict | None) -> list[Path]:
    """Return the storage files metadata.yaml (``info``) lists, or without it the .mcap files."""
    metadata = bag_dir / fmt.METADATA_FILE
    if info is not None:
        storage = info.get('storage_identifier')
        if storage != fmt.STORAGE_IDENTIFIER:
            raise fmt.BagFormatError(f'{metadata}: storage {storage!r} is not supported '
                                     f'(only {fmt.STORAGE_IDENTIFIER})')
        names = info.get('relative_file_paths') or []
        if not isinstance(names, list) or not all(isinstance(n, str) and n for n in names):
            raise fmt.BagFormatError(f'{metadata}: relative_file_paths is not a list of file '
                                     f'names')
        files = [bag_dir / Path(name).name for name in names]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise fmt.BagFormatError(f"{metadata}: storage file(s) missing: {', '.join(missing)}")
        if not files:
            raise fmt.BagFormatError(f'{metadata}: lists no storage file')
        return files
    files = sorted(bag_dir.glob('*.mcap'))
    if not files:
        raise fmt.BagFormatError(f'{bag_dir}: not a bag (no metadata.yaml and no .mcap file)')
    return files
