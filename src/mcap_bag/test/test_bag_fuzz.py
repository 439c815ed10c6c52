"""
Fuzz tests of the bag reader: random bytes, and cut or damaged copies of a real bag.

What the replay (``open_bag``, ``Bag.messages``), ``bag_summary`` (``read_topics``,
``message_counts``) and ``analyze`` (through ``open_bag`` and ``decoder``) read must never
raise anything but the reader's one-line :class:`~mcap_bag.bag_format.BagFormatError`
(``message_counts``: ValueError, its documented refusal of a bag without a summary); what a
damaged file still holds is read, and nothing that was not written comes out of it.
"""

from __future__ import annotations

import io
from pathlib import Path
import shutil
import struct
from typing import NamedTuple

from hypothesis import event, given, HealthCheck, settings, strategies as st
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import breakup_chunk, StreamReader
from mcap_bag import bag_format as fmt
from mcap_bag.bag_reader import MCAP_MAGIC, open_bag
from mcap_bag.bag_reading import message_counts, read_topics
import pytest
from test_bag_io import write_bag

FUZZ = settings(max_examples=300, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])
COUNT = 60          # clock and pose messages each: 120 messages in ~9 chunks of 1 KiB
# Offsets into a file, taken modulo its size: uniform over the 13 kB bag (hypothesis' unbounded
# integers would favour its first bytes).
POSITIONS = st.integers(min_value=0, max_value=2**20)


class Original(NamedTuple):
    """
    A small closed bag: its .mcap bytes, metadata.yaml bytes, messages (topic, log time, data).

    Each chunk's first and end offset in the file with the messages it holds, and where the summary
    starts (the data section, ended by its DataEnd record, is before).
    """

    mcap_bytes: bytes
    metadata: bytes
    messages: set[tuple[str, int, bytes]]
    chunks: list[tuple[int, int, set[tuple[str, int, bytes]]]]
    summary_start: int

    def __repr__(self) -> str:               # what hypothesis prints for a failing example
        return f'Original({len(self.mcap_bytes)} B, {len(self.messages)} messages)'


@pytest.fixture(scope='module')
def original(tmp_path_factory) -> Original:
    bag_dir = tmp_path_factory.mktemp('fuzz') / 'orig'
    write_bag(bag_dir, COUNT, chunk_size=1024)
    data = (bag_dir / 'orig_0.mcap').read_bytes()
    summary = make_reader(io.BytesIO(data)).get_summary()
    chunks, messages = [], set()
    for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        end = index.chunk_start_offset + index.chunk_length
        chunk = next(StreamReader(io.BytesIO(data[index.chunk_start_offset:end]),
                                  skip_magic=True, emit_chunks=True).records)
        held = {(summary.channels[m.channel_id].topic, m.log_time, bytes(m.data))
                for m in breakup_chunk(chunk) if isinstance(m, Message)}
        chunks.append((index.chunk_start_offset, end, held))
        messages |= held
    assert len(messages) == 2 * COUNT and len(chunks) > 3
    summary_start = struct.unpack('<BQQQI', data[-37:-8])[2]       # the footer's field
    return Original(data, (bag_dir / fmt.METADATA_FILE).read_bytes(), messages, chunks,
                    summary_start)


def copy_with(original, tmp_path: Path, data: bytes, metadata: bytes | None = None) -> Path:
    """Return a bag directory like the original, its .mcap file (and metadata.yaml) replaced."""
    bag_dir = tmp_path / 'orig'
    if bag_dir.exists():
        shutil.rmtree(bag_dir)
    bag_dir.mkdir()
    (bag_dir / 'orig_0.mcap').write_bytes(data)
    (bag_dir / fmt.METADATA_FILE).write_bytes(original.metadata if metadata is None
                                              else metadata)
    return bag_dir


def read_everything(path: Path) -> tuple[set[tuple[str, int, bytes]] | None, list[str]]:
    """
    Return what every entry point reads from ``path`` (None when the reader refused it).

    And the reader's problem lines.

    Fails the test on any exception but the documented refusals, or a message not one line.
    """
    try:
        bag = open_bag(path)
    except fmt.BagFormatError as err:
        assert '\n' not in str(err).strip() and str(err).strip(), repr(err)
        event('refused')
        return None, []
    read = {(m.topic, m.log_time_ns, m.data) for m in bag.messages()}
    event(f"read {'nothing' if not read else 'some'}, {len(bag.problems)} problem lines")
    assert all(line and '\n' not in line for line in bag.problems), bag.problems
    try:
        decoded = read_topics(path)
    except fmt.BagFormatError as err:      # a type the damage renamed: no definition for it
        assert '\n' not in str(err).strip(), repr(err)
    else:
        assert sum(len(rows) for rows in decoded.values()) <= len(read)
    try:
        counts = message_counts(path)
    except ValueError as err:
        assert '\n' not in str(err).strip(), repr(err)
    else:
        assert all(isinstance(n, int) and n >= 0 for n in counts.values()), counts
    return read, bag.problems


@FUZZ
@given(data=st.binary(max_size=4096), magic=st.booleans(), as_dir=st.booleans())
def test_random_bytes_are_refused_or_read_as_nothing(tmp_path, original, data, magic, as_dir):
    data = MCAP_MAGIC + data if magic else data
    if as_dir:
        path = copy_with(original, tmp_path, data)
    else:
        path = tmp_path / 'random.mcap'
        path.write_bytes(data)
    read, _ = read_everything(path)
    assert not read or read <= original.messages   # random bytes do not make messages


@FUZZ
@given(cut=POSITIONS)
def test_a_cut_bag_gives_every_chunk_before_the_cut(tmp_path, original, cut):
    data = original.mcap_bytes
    cut %= len(data) + 1
    read, problems = read_everything(copy_with(original, tmp_path, data[:cut]))
    if cut < len(MCAP_MAGIC):
        assert read is None                   # not even the magic: refused
        return
    expected = set().union(*[held for _, end, held in original.chunks if end <= cut])
    assert read == (original.messages if cut == len(data) else expected)
    assert read == original.messages or problems        # a loss is never silent
    if cut >= original.summary_start:                   # the data section is whole
        assert read == original.messages and not problems, problems


MUTATIONS = st.lists(st.tuples(st.sampled_from(['flip', 'overwrite', 'delete', 'insert']),
                               POSITIONS, st.binary(min_size=1, max_size=16)),
                     min_size=1, max_size=4)


def mutate(data: bytes, mutations) -> bytes:
    out = bytearray(data)
    for kind, where, payload in mutations:
        at = where % (len(out) + 1)
        if kind == 'flip' and at < len(out):
            out[at] ^= payload[0] or 1
        elif kind == 'overwrite':
            out[at:at + len(payload)] = payload
        elif kind == 'delete':
            del out[at:at + len(payload)]
        elif kind == 'insert':
            out[at:at] = payload
    return bytes(out)


@FUZZ
@given(where=POSITIONS, flip=st.integers(min_value=1, max_value=255))
def test_a_damaged_byte_costs_at_most_its_chunk(tmp_path, original, where, flip):
    """
    Chunk CRCs guard the data, the summary CRC guards the index.

    Damage in a chunk loses that chunk only, and says so; damage elsewhere (summary, footer,
    message indexes) loses nothing.
    """
    data = bytearray(original.mcap_bytes)
    where %= len(data)
    data[where] ^= flip
    read, problems = read_everything(copy_with(original, tmp_path, bytes(data)))
    if where < len(MCAP_MAGIC):
        assert read is None
        return
    kept = set().union(*[held for start, end, held in original.chunks
                         if not start <= where < end])
    assert kept <= read <= original.messages
    assert read == original.messages or problems


@FUZZ
@given(mutations=MUTATIONS)
def test_a_damaged_bag_gives_only_what_was_written(tmp_path, original, mutations):
    damaged = mutate(original.mcap_bytes, mutations)
    read, _ = read_everything(copy_with(original, tmp_path, damaged))
    # What comes out was written: the stamp and the bytes (the topic name can come from a
    # damaged record outside the CRC-checked chunks).
    written = {(t, d) for _, t, d in original.messages}
    assert read is None or {(t, d) for _, t, d in read} <= written


@FUZZ
@given(mutations=MUTATIONS, cut=POSITIONS)
def test_a_damaged_metadata_yaml_is_refused_in_one_line_or_ignored(tmp_path, original,
                                                                   mutations, cut):
    metadata = mutate(original.metadata, mutations)
    metadata = metadata[:cut % (len(metadata) + 1)]
    read, problems = read_everything(copy_with(original, tmp_path, original.mcap_bytes, metadata))
    assert read is None or (read == original.messages and not problems)
