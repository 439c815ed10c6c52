"""Read the messages of a bag directory (or one .mcap file) in log-time order (no rclpy).

The replay uses this core. :func:`open_bag` checks that the path is a bag and lists its
topics; :meth:`Bag.messages` yields each message's topic, type, log time and CDR bytes. A
truncated or damaged MCAP file (a recorder killed before it wrote the summary, a cut copy, a
corrupt chunk) is read as far as it is readable; :attr:`Bag.problems` then says, one line per
file, what could not be read.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from quad_sim import bag_format as fmt

MCAP_MAGIC = b'\x89MCAP0\r\n'


@dataclass(frozen=True)
class BagMessage:
    topic: str
    type_name: str         # pkg/msg/Type
    log_time_ns: int
    data: bytes            # CDR, with its encapsulation header


@dataclass
class _File:
    path: Path
    has_summary: bool = False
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
        """The messages of ``topics`` (all when None), file by file, in log-time order.

        Stops reading a file at its first unreadable part and appends a line to
        :attr:`problems` saying what was lost.
        """
        wanted = set(self.topics if topics is None else topics)
        for bag_file in self.files:
            yield from _read_file(bag_file, wanted, self.problems)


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


def _read_file(bag_file: _File, wanted: set[str], problems: list[str]) -> Iterator[BagMessage]:
    tracker = _Tracker()
    if bag_file.has_summary:
        try:
            with bag_file.path.open('rb') as stream:
                reader = make_reader(stream, validate_crcs=True)
                for schema, channel, message in reader.iter_messages(topics=sorted(wanted)):
                    yield tracker.note(BagMessage(channel.topic, _type_name(schema, channel),
                                                  message.log_time, bytes(message.data)))
            return
        except Exception as err:   # any damage: keep what was read, say it
            expected = sum(n for t, n in (bag_file.counts or {}).items() if t in wanted)
            lost = f' ({expected - tracker.count} of {expected} messages lost)' if expected else ''
            problems.append(f'{bag_file.path}: damaged ({_reason(err)}): '
                            f'{tracker.describe()}{lost}')
            return
    # No summary: a file whose writer did not finish. Read its records in file order, each
    # chunk's messages in log-time order, until the first incomplete or damaged record.
    good_until = 0
    size = bag_file.path.stat().st_size
    try:
        with bag_file.path.open('rb') as stream:
            schemas: dict[int, Schema] = {}
            channels: dict[int, Channel] = {}
            records = StreamReader(stream, emit_chunks=True, validate_crcs=True,
                                   record_size_limit=max(size, 1)).records
            for record in records:
                if isinstance(record, Chunk):
                    inner = breakup_chunk(record, validate_crc=True)
                    pending = []
                    for item in inner:
                        if isinstance(item, Message):
                            pending.append(item)
                        else:
                            _note_definition(item, schemas, channels)
                    pending.sort(key=lambda m: m.log_time)
                else:
                    pending = [record] if isinstance(record, Message) else []
                    _note_definition(record, schemas, channels)
                for message in pending:
                    channel = channels.get(message.channel_id)
                    if channel is None:
                        raise McapError(f'message on unknown channel {message.channel_id}')
                    if channel.topic in wanted:
                        yield tracker.note(BagMessage(
                            channel.topic, _type_name(schemas.get(channel.schema_id), channel),
                            message.log_time, bytes(message.data)))
                good_until = stream.tell()
    except Exception as err:       # the end of what is readable
        problems.append(f'{bag_file.path}: truncated or damaged after byte {good_until} of '
                        f'{size} ({_reason(err)}; no summary): {tracker.describe()}')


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


def _inspect(path: Path) -> _File:
    """Topics and counts of one MCAP file, from its summary or, without one, a scan."""
    _check_mcap(path)
    bag_file = _File(path)
    try:
        with path.open('rb') as stream:
            summary = make_reader(stream).get_summary()
    except Exception:              # no readable summary: scan below
        summary = None
    if summary is not None and summary.chunk_indexes:
        bag_file.has_summary = True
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
                                       validate_crcs=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channel_schemas.setdefault(record.topic, record.schema_id)
    except Exception:              # stop at the end of what is readable
        pass
    bag_file.topics = {topic: fmt.full_type_name(schemas[sid])
                       for topic, sid in channel_schemas.items() if sid in schemas}
    return bag_file


def open_bag(path: str | Path) -> Bag:
    """Open a bag directory (``metadata.yaml`` + .mcap files) or a single .mcap file.

    Raise :class:`quad_sim.bag_format.BagFormatError` (one-line message) when the path does not
    exist or is not such a bag.
    """
    path = Path(path)
    if not path.exists():
        raise fmt.BagFormatError(f'{path}: no such file or directory')
    if path.is_dir():
        files = _storage_files(path)
    else:
        files = [path]
    opened = [_inspect(f) for f in files]
    topics: dict[str, str] = {}
    for bag_file in opened:
        for topic, type_name in bag_file.topics.items():
            topics.setdefault(topic, type_name)
    if path.is_dir() and (path / fmt.METADATA_FILE).exists():
        # metadata.yaml lists topics whose channel a crash kept out of the readable part.
        for entry in fmt.read_metadata(path).get('topics_with_message_count') or []:
            meta = entry.get('topic_metadata', {}) if isinstance(entry, dict) else {}
            if meta.get('name') and meta.get('type'):
                topics.setdefault(meta['name'], fmt.full_type_name(meta['type']))
    expected = None
    if all(f.counts is not None for f in opened):
        expected = {}
        for bag_file in opened:
            for topic, count in bag_file.counts.items():
                expected[topic] = expected.get(topic, 0) + count
    return Bag(path, opened, topics, expected)


def _storage_files(bag_dir: Path) -> list[Path]:
    metadata = bag_dir / fmt.METADATA_FILE
    if metadata.exists():
        info = fmt.read_metadata(bag_dir)
        storage = info.get('storage_identifier')
        if storage != fmt.STORAGE_IDENTIFIER:
            raise fmt.BagFormatError(f'{metadata}: storage {storage!r} is not supported '
                                     f'(only {fmt.STORAGE_IDENTIFIER})')
        names = info.get('relative_file_paths') or []
        files = [bag_dir / Path(str(name)).name for name in names]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise fmt.BagFormatError(f'{metadata}: storage file(s) missing: {", ".join(missing)}')
        if not files:
            raise fmt.BagFormatError(f'{metadata}: lists no storage file')
        return files
    files = sorted(bag_dir.glob('*.mcap'))
    if not files:
        raise fmt.BagFormatError(f'{bag_dir}: not a bag (no metadata.yaml and no .mcap file)')
    return files
