"""
The on-disk layout of a rosbag2 bag directory with MCAP storage, as ROS 2 Jazzy writes it.

No rclpy here: the recorder, the replay and the tests share these pieces.

A bag is a directory ``<name>/`` holding ``metadata.yaml`` and ``<name>_0.mcap``
(``ros2 bag record -s mcap -o <name>`` names its first file that way). The MCAP file uses the
``ros2`` profile: one schema per message type (encoding ``ros2msg``, the full definition of
:func:`message_definition`), one channel per topic (message encoding ``cdr``, channel metadata
``offered_qos_profiles`` and ``topic_type_hash``), chunks, message indexes and a summary, and a
metadata record ``rosbag2`` whose ``serialized_metadata`` holds the bag's metadata (without the
``rosbag2_bagfile_information`` key) so the MCAP file alone is a bag, too.

Sources of the format facts (no code taken from them):

* rosbag2 ``docs/message_definition_encoding.md`` and
  ``rosbag2_cpp/src/rosbag2_cpp/message_definitions/local_message_definition_source.cpp``: the
  ``ros2msg`` concatenation (the type's .msg text, then per dependency a newline, a line of 80
  ``=``, a line ``MSG: pkg/Type`` and its text; each dependency once, depth first, in sorted
  order per message).
* rosbag2 ``rosbag2_storage/src/rosbag2_storage/qos.cpp`` (version 9: policies as lower-case
  names, ``unknown`` for UNKNOWN; durations as ``sec``/``nsec``), ``rosbag2_storage_mcap``'s
  ``mcap_storage.cpp`` (channel metadata keys, the ``rosbag2`` metadata record) and the
  metadata encoder in ``rosbag2_storage/yaml.hpp`` (key names and order).
* ``rosbags`` 0.11 ``rosbag2/metadata.py`` and ``writer.py``, which read and write version 9.
* OMG DDS-XTypes 1.3, 7.6.3.1.2 (the 4-byte encapsulation header of serialized data).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
import importlib
import json
import os
from pathlib import Path
from typing import Any, Iterable, Mapping

from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
import yaml

METADATA_FILE = 'metadata.yaml'
METADATA_VERSION = 9          # rosbag2 metadata version of ROS 2 Jazzy
ROS_DISTRO = 'jazzy'
STORAGE_IDENTIFIER = 'mcap'
SERIALIZATION_FORMAT = 'cdr'
MCAP_PROFILE = 'ros2'
SCHEMA_ENCODING = 'ros2msg'
MCAP_METADATA_NAME = 'rosbag2'             # name of the MCAP metadata record rosbag2 writes
MCAP_METADATA_KEY = 'serialized_metadata'
CHANNEL_QOS_KEY = 'offered_qos_profiles'
CHANNEL_HASH_KEY = 'topic_type_hash'
DEFINITION_SEPARATOR = '=' * 80
NO_TIME_NS = 2**63 - 1   # starting_time of a bag without messages (rosbag2's time_point::max)

PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'})
TIME_TYPE = 'builtin_interfaces/Time'
HEADER_TYPE = 'std_msgs/Header'


class BagFormatError(ValueError):
    """A type name, message definition or bag file is not what the format expects."""


# --------------------------------------------------------------------------- type names

def split_type_name(type_name: str) -> tuple[str, str]:
    """``'pkg/msg/Type'`` or ``'pkg/Type'`` -> ``('pkg', 'Type')``; raise BagFormatError."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        parts = [parts[0], parts[2]]
    if len(parts) != 2 or not all(part.isidentifier() for part in parts):
        raise BagFormatError(f"{type_name!r} is not a message type name like 'pkg/msg/Type'")
    return parts[0], parts[1]


def full_type_name(type_name: str) -> str:
    """Return the ROS 2 spelling ``pkg/msg/Type`` of ``pkg/Type`` or ``pkg/msg/Type``."""
    package, name = split_type_name(type_name)
    return f'{package}/msg/{name}'


def message_class(type_name: str) -> type:
    """
    Return the generated Python class of a message type (``import <pkg>.msg``, then the name).

    Raise :class:`BagFormatError` with a one-line reason when it is not installed.
    """
    package, name = split_type_name(type_name)
    try:
        module = importlib.import_module(f'{package}.msg')
    except ImportError:
        raise BagFormatError(f'message type {full_type_name(type_name)} is not installed '
                             f'(no Python module {package}.msg)') from None
    cls = getattr(module, name, None)
    if not isinstance(cls, type):
        raise BagFormatError(f'message type {full_type_name(type_name)} is not installed '
                             f'({package}.msg has no {name})')
    return cls


# --------------------------------------------------------------------------- .msg definitions

@lru_cache(maxsize=None)
def _msg_text(short_name: str) -> str:
    package, name = short_name.split('/')
    try:
        share = get_package_share_directory(package)
    except (PackageNotFoundError, ValueError, LookupError):
        raise BagFormatError(f'no package {package!r} in the ament index '
                             f'(AMENT_PREFIX_PATH), needed for {short_name}') from None
    path = Path(share) / 'msg' / f'{name}.msg'
    try:
        return path.read_text(encoding='utf-8')
    except OSError:
        raise BagFormatError(f'no message definition {path} for {short_name}') from None


@dataclass(frozen=True)
class _FieldLine:
    """The type part of one field line of a .msg file."""

    line_index: int
    type_token: str      # as written, e.g. 'geometry_msgs/Pose[<=3]'
    base: str            # without array suffix or string bound, e.g. 'geometry_msgs/Pose'
    is_array: bool


def _field_lines(text: str) -> list[_FieldLine]:
    """Field lines of a .msg text (comments, blank lines and constants skipped)."""
    fields = []
    for index, raw in enumerate(text.splitlines()):
        line = raw.split('#', 1)[0].strip() if not raw.lstrip().startswith('#') else ''
        if not line:
            continue
        type_token, _, rest = line.replace('\t', ' ').partition(' ')
        if '=' in rest:      # 'TYPE NAME=VALUE' is a constant (the rule rosidl's parser uses)
            continue
        base, is_array = type_token, False
        if base.endswith(']') and '[' in base:
            base, is_array = base[:base.index('[')], True
        if '<=' in base:     # bounded string: string<=N, wstring<=N
            base = base.split('<=', 1)[0]
        fields.append(_FieldLine(index, type_token, base, is_array))
    return fields


def _resolve(base: str, package: str) -> str | None:
    """Short name ``pkg/Type`` of a field's type, None for a primitive type."""
    if base in PRIMITIVE_TYPES:
        return None
    if '/' in base:
        return '/'.join(split_type_name(base))
    if base == 'Header':     # the ROS 1 shorthand: std_msgs/Header from any package
        return HEADER_TYPE
    return f'{package}/{base}'


def _definition_text(short_name: str) -> tuple[str, list[str]]:
    """Return the .msg text of a type (bare ``Header`` spelled out) and its sorted dependencies."""
    package = short_name.split('/')[0]
    text = _msg_text(short_name)
    lines = text.split('\n')
    dependencies = set()
    for item in _field_lines(text):
        resolved = _resolve(item.base, package)
        if resolved is None:
            continue
        dependencies.add(resolved)
        if item.base == 'Header' and package != 'std_msgs':
            # Parsers resolve a bare name in the message's own package: write it out.
            line = lines[item.line_index]
            start = line.index(item.type_token)
            lines[item.line_index] = (line[:start] + HEADER_TYPE
                                      + item.type_token[len('Header'):]
                                      + line[start + len(item.type_token):])
    return '\n'.join(lines), sorted(dependencies)


def message_definition(type_name: str) -> str:
    """
    Return the full ``ros2msg`` schema text of a message type, as ``ros2 bag record`` stores it.

    The type's .msg text (from ``<share of pkg>/msg/<Type>.msg`` in the ament index), then each
    message type it uses, recursively and each once: a newline, a line of 80 ``=``, a line
    ``MSG: pkg/Type`` and that type's .msg text. Comments, constants and default values are
    kept as written; ``builtin_interfaces/Time`` is included like any other type.
    """
    root = '/'.join(split_type_name(type_name))
    seen = {root}

    def append(short_name: str) -> str:
        text, dependencies = _definition_text(short_name)
        for dependency in dependencies:
            if dependency in seen:
                continue
            seen.add(dependency)
            text += f'\n{DEFINITION_SEPARATOR}\nMSG: {dependency}\n' + append(dependency)
        return text

    return append(root)


@lru_cache(maxsize=None)
def has_leading_stamp(type_name: str) -> bool:
    """
    Whether a type's serialized form starts with a ``builtin_interfaces/Time``.

    True for ``Time`` itself and for types whose first field is (recursively) such a type:
    ``rosgraph_msgs/Clock`` and every type with a ``std_msgs/Header`` first.
    """
    short_name = '/'.join(split_type_name(type_name))
    if short_name == TIME_TYPE:
        return True
    fields = _field_lines(_msg_text(short_name))
    if not fields or fields[0].is_array:
        return False
    first = _resolve(fields[0].base, short_name.split('/')[0])
    return first is not None and has_leading_stamp(first)


@lru_cache(maxsize=None)
def type_description_hash(type_name: str) -> str:
    """Return the type's RIHS01 hash from the ``<Type>.json`` that rosidl installs, or ''."""
    package, name = split_type_name(type_name)
    try:
        path = Path(get_package_share_directory(package)) / 'msg' / f'{name}.json'
        hashes = json.loads(path.read_text(encoding='utf-8'))['type_hashes']
    except (PackageNotFoundError, ValueError, LookupError, OSError, KeyError, TypeError):
        return ''
    wanted = f'{package}/msg/{name}'
    for entry in hashes:
        if isinstance(entry, dict) and entry.get('type_name') == wanted:
            return str(entry.get('hash_string', ''))
    return ''


# --------------------------------------------------------------------------- CDR stamps

# --------------------------------------------------------------------------- QoS

HISTORY_NAMES = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
RELIABILITY_NAMES = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
                     4: 'best_available'}
DURABILITY_NAMES = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown',
                    4: 'best_available'}
LIVELINESS_NAMES = {0: 'system_default', 1: 'automatic', 2: 'manual_by_node',
                    3: 'manual_by_topic', 4: 'unknown', 5: 'best_available'}
"""rmw enum values -> the names rosbag2 (metadata version 9) writes."""


def duration_dict(nanoseconds: int) -> dict[str, int]:
    """
    Return a QoS duration as rosbag2 writes it.

    Infinite is 2**63 - 1 ns: 9223372036 s 854775807 ns.
    """
    return {'sec': int(nanoseconds) // 1_000_000_000, 'nsec': int(nanoseconds) % 1_000_000_000}


def qos_profile_dict(history: int, depth: int, reliability: int, durability: int,
                     deadline_ns: int, lifespan_ns: int, liveliness: int,
                     liveliness_lease_duration_ns: int,
                     avoid_ros_namespace_conventions: bool) -> dict[str, Any]:
    """One offered QoS profile in rosbag2's version-9 form, from rmw enum values and ns."""
    return {
        'history': HISTORY_NAMES.get(int(history), 'unknown'),
        'depth': int(depth),
        'reliability': RELIABILITY_NAMES.get(int(reliability), 'unknown'),
        'durability': DURABILITY_NAMES.get(int(durability), 'unknown'),
        'deadline': duration_dict(deadline_ns),
        'lifespan': duration_dict(lifespan_ns),
        'liveliness': LIVELINESS_NAMES.get(int(liveliness), 'unknown'),
        'liveliness_lease_duration': duration_dict(liveliness_lease_duration_ns),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)   # libyaml's when PyYAML has it


def _dump(data: Any) -> str:
    return yaml.dump(data, Dumper=_DUMPER, default_flow_style=False, sort_keys=False,
                     allow_unicode=True)


def serialize_qos_profiles(profiles: Iterable[Mapping[str, Any]]) -> str:
    """Return the channel-metadata string of ``offered_qos_profiles``: the YAML list as text."""
    profiles = [dict(profile) for profile in profiles]
    return _dump(profiles) if profiles else ''


def parse_qos_profiles(text: str) -> list[dict[str, Any]]:
    """Inverse of :func:`serialize_qos_profiles` (``[]`` for an empty string)."""
    loaded = yaml.safe_load(text) if text.strip() else []
    if not isinstance(loaded, list):
        raise BagFormatError(f'offered_qos_profiles: expected a YAML list, got {text!r}')
    return loaded


# --------------------------------------------------------------------------- metadata.yaml

@dataclass
class TopicSummary:
    """One topic of a bag: what ``topics_with_message_count`` lists."""

    name: str
    type_name: str                 # pkg/msg/Type (metadata.yaml key: type)
    message_count: int = 0
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_description_hash: str = ''


@dataclass
class BagSummary:
    """What was recorded: enough to write metadata.yaml (one storage file)."""

    file_name: str                 # the .mcap file, relative to the bag directory
    topics: list[TopicSummary] = field(default_factory=list)
    start_ns: int | None = None    # earliest log time, None without messages
    end_ns: int | None = None      # latest log time
    custom_data: dict[str, str] = field(default_factory=dict)

    @property
    def message_count(self) -> int:
        return sum(topic.message_count for topic in self.topics)


def bag_metadata(summary: BagSummary) -> dict[str, Any]:
    """
    Return the ``rosbag2_bagfile_information`` mapping of a version-9 ``metadata.yaml``.

    Keys in the order rosbag2's encoder writes them. Without messages, ``starting_time`` is
    2**63 - 1 and ``duration`` 0, as rosbag2 and rosbags write an empty bag.
    """
    start = NO_TIME_NS if summary.start_ns is None else int(summary.start_ns)
    duration = 0 if summary.start_ns is None else int(summary.end_ns) - int(summary.start_ns)
    count = summary.message_count
    return {
        'version': METADATA_VERSION,
        'storage_identifier': STORAGE_IDENTIFIER,
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {
                'topic_metadata': {
                    'name': topic.name,
                    'type': topic.type_name,
                    'serialization_format': SERIALIZATION_FORMAT,
                    'offered_qos_profiles': [dict(p) for p in topic.offered_qos_profiles],
                    'type_description_hash': topic.type_description_hash,
                },
                'message_count': topic.message_count,
            }
            for topic in summary.topics
        ],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [summary.file_name],
        'files': [{
            'path': summary.file_name,
            'starting_time': {'nanoseconds_since_epoch': start},
            'duration': {'nanoseconds': duration},
            'message_count': count,
        }],
        'custom_data': dict(summary.custom_data) or None,
        'ros_distro': ROS_DISTRO,
    }


def metadata_yaml(summary: BagSummary) -> str:
    """Return the text of ``metadata.yaml``."""
    return _dump({'rosbag2_bagfile_information': bag_metadata(summary)})


def serialized_metadata(summary: BagSummary) -> str:
    """
    Return the value of the MCAP ``rosbag2`` metadata record.

    (the mapping without its top key).
    """
    return _dump(bag_metadata(summary))


def write_metadata(bag_dir: str | Path, summary: BagSummary) -> Path:
    """Write ``<bag_dir>/metadata.yaml`` atomically (temporary file, then rename)."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_name(METADATA_FILE + '.tmp')
    tmp.write_text(metadata_yaml(summary), encoding='utf-8')
    os.replace(tmp, path)
    return path


def read_metadata(bag_dir: str | Path) -> dict[str, Any]:
    """Return the ``rosbag2_bagfile_information`` mapping of a bag directory's metadata.yaml."""
    path = Path(bag_dir) / METADATA_FILE
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError as err:
        raise BagFormatError(f'{path}: cannot read ({err.strerror or err})') from None
    except UnicodeDecodeError:
        raise BagFormatError(f'{path}: not UTF-8 text') from None
    except yaml.YAMLError:
        raise BagFormatError(f'{path}: malformed YAML') from None
    info = data.get('rosbag2_bagfile_information') if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise BagFormatError(f'{path}: no rosbag2_bagfile_information mapping')
    return info


def storage_file_name(bag_dir: str | Path) -> str:
    """``<name>_0.mcap``: the first storage file of bag directory ``<name>``."""
    return f'{Path(bag_dir).resolve().name}_0.mcap'
