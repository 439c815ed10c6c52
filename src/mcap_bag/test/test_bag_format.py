"""
Unit tests of mcap_bag.bag_format: message definitions, CDR stamps, QoS and metadata.yaml.

Message definitions are checked by the two readers of the field (mcap-ros2-support's dynamic
decoder and rosbags' msg parser): both must parse our text and decode the bytes rclpy
serialized to the same fields and values.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
import struct

from mcap_bag import bag_format as fmt
from mcap_ros2._dynamic import generate_dynamic
import numpy as np
import pytest
from quad_common import topics
from quad_common.cdr import stamp_ns_from_cdr
from rclpy.serialization import serialize_message
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
import yaml

STAMP_NS = 1_700_000_123 * 10**9 + 456_789_012
OTHER_TYPES = [
    'geometry_msgs/msg/Quaternion',        # default values
    'shape_msgs/msg/SolidPrimitive',       # constants, bounded array, nested bare names
    'sensor_msgs/msg/BatteryState',        # constants, float arrays, strings, Header
    'rmw_dds_common/msg/NodeEntitiesInfo',  # bounded strings, arrays of a same-package type
    'rcl_interfaces/msg/ParameterDescriptor',
    'std_msgs/msg/Header',
    'builtin_interfaces/msg/Time',
]
CONTRACT_TYPES = sorted(set(topics.TOPIC_TYPES.values()))
UNSTAMPED_CONTRACT_TYPES = ['visualization_msgs/msg/MarkerArray']   # logged at the latest /clock
STAMPED_CONTRACT_TYPES = [t for t in CONTRACT_TYPES if t not in UNSTAMPED_CONTRACT_TYPES]


def stamped(type_name: str, ns: int = STAMP_NS):
    """Return a default message of ``type_name`` with its leading stamp (and frame) set."""
    msg = fmt.message_class(type_name)()
    sec, nanosec = divmod(ns, 10**9)
    if hasattr(msg, 'header'):
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id = topics.WORLD_FRAME
    elif hasattr(msg, 'clock'):
        msg.clock.sec, msg.clock.nanosec = sec, nanosec
    if type_name == 'nav_msgs/msg/Path':
        msg.poses = [stamped('geometry_msgs/msg/PoseStamped', ns + k) for k in range(3)]
        msg.poses[1].pose.position.y = -2.5
    if type_name == 'diagnostic_msgs/msg/DiagnosticArray':
        status = fmt.message_class('diagnostic_msgs/msg/DiagnosticStatus')(
            level=b'\x02', name='mission', message='ok', hardware_id='quad')
        status.values = [fmt.message_class('diagnostic_msgs/msg/KeyValue')(key='k', value='v')]
        msg.status = [status, status]
    return msg


def plain(value):
    """Return a decoded message (mcap_ros2 or rosbags object) as nested dicts and lists."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if dataclasses.is_dataclass(value):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not f.name.startswith('__') and not f.name.isupper()}   # no constants
    if hasattr(value, '__slots__') and not isinstance(value, (int, float, str)):
        return {name: plain(getattr(value, name)) for name in value.__slots__}
    return value


def rclpy_field_names(msg) -> list[str]:
    return list(msg.get_fields_and_field_types())


def decode_both(type_name: str, text: str, data: bytes):
    decoded_mcap = generate_dynamic(type_name, text)[type_name](data)
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, type_name))
    decoded_rosbags = store.deserialize_cdr(data, type_name)
    return decoded_mcap, decoded_rosbags


@pytest.mark.parametrize('type_name', CONTRACT_TYPES + OTHER_TYPES)
def test_definition_is_read_alike_by_mcap_ros2_and_rosbags(type_name):
    text = fmt.message_definition(type_name)
    msg = stamped(type_name)
    decoded_mcap, decoded_rosbags = decode_both(type_name, text, serialize_message(msg))
    a, b = plain(decoded_mcap), plain(decoded_rosbags)
    assert list(a) == list(b) == rclpy_field_names(msg)
    assert a == b


@pytest.mark.parametrize('type_name', CONTRACT_TYPES + OTHER_TYPES)
def test_definition_holds_each_dependency_once(type_name):
    text = fmt.message_definition(type_name)
    package, name = fmt.split_type_name(type_name)
    share = Path(fmt.get_package_share_directory(package))
    assert text.startswith((share / 'msg' / f'{name}.msg').read_text())
    sections = text.split(f"\n{'=' * 80}\n")
    names = [s.splitlines()[0] for s in sections[1:]]
    assert all(n.startswith('MSG: ') for n in names)
    assert len(set(names)) == len(names)
    assert f'MSG: {package}/{name}' not in names
    # Every type used is defined: rosbags resolves the whole set from the text alone.
    types = get_types_from_msg(text, type_name)
    assert fmt.full_type_name(type_name) in types


def test_pose_stamped_definition_matches_rosbags_own():
    """
    Check our definition text against the one rosbags generates.

    Rosbags generates rosbag2's ros2msg text from its Jazzy store; ours has the comments too.

    But the same sections in the same order (rosbag2 sorts dependencies by name).
    """
    ours = fmt.message_definition('geometry_msgs/msg/PoseStamped')
    theirs, _ = get_typestore(Stores.ROS2_JAZZY).generate_msgdef(
        'geometry_msgs/msg/PoseStamped', ros_version=2)

    def headers(text):
        return [line for line in text.splitlines() if line.startswith('MSG: ')]
    assert headers(ours) == ['MSG: geometry_msgs/Pose', 'MSG: geometry_msgs/Point',
                             'MSG: geometry_msgs/Quaternion', 'MSG: std_msgs/Header',
                             'MSG: builtin_interfaces/Time']
    assert set(headers(ours)) == set(headers(theirs))


@pytest.fixture
def sample_package(tmp_path, monkeypatch):
    """
    Return an ament prefix with package ``quad_test_msgs``, first on AMENT_PREFIX_PATH.

    Its .msg files use every part of the syntax.
    """
    share = tmp_path / 'share' / 'quad_test_msgs'
    (share / 'msg').mkdir(parents=True)
    index = tmp_path / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'quad_test_msgs').write_text('')
    (share / 'msg' / 'Sample.msg').write_text(
        '# A sample of the .msg syntax.\n'
        '\n'
        'Header header            # the ROS 1 shorthand for std_msgs/Header\n'
        'int32 ANSWER=42\n'
        'string GREETING="hi # not a comment"\n'
        '  # an indented comment\n'
        'float64 x 1.5            # a default value\n'
        'float64[3] fixed\n'
        'int16[] dynamic\n'
        'int16[<=4] bounded\n'
        'string<=8 short_name\n'
        'string[<=2] names\n'
        'geometry_msgs/Point[<=3] points\n'
        'Inner inner\n'
        'Inner[] inners\n'
        'bool flag true')                       # no newline at the end of the file
    (share / 'msg' / 'Inner.msg').write_text(
        'uint8 FLAG=1\n'
        'builtin_interfaces/Duration d\n'
        'byte b\n'
        'char c\n')
    monkeypatch.setenv('AMENT_PREFIX_PATH',
                       f"{tmp_path}:{__import__('os').environ.get('AMENT_PREFIX_PATH', '')}")
    return share


def test_definition_of_every_syntax_element(sample_package):
    text = fmt.message_definition('quad_test_msgs/msg/Sample')
    first = text.split('\n' + '=' * 80 + '\n')[0]
    assert first.splitlines()[2] == \
        'std_msgs/Header header            # the ROS 1 shorthand for std_msgs/Header'
    assert 'string GREETING="hi # not a comment"' in first
    headers = [line for line in text.splitlines() if line.startswith('MSG: ')]
    assert headers == ['MSG: geometry_msgs/Point', 'MSG: quad_test_msgs/Inner',
                       'MSG: builtin_interfaces/Duration', 'MSG: std_msgs/Header',
                       'MSG: builtin_interfaces/Time']
    types = get_types_from_msg(text, 'quad_test_msgs/msg/Sample')
    consts, fields = types['quad_test_msgs/msg/Sample']
    assert [c[0] for c in consts] == ['ANSWER', 'GREETING']
    assert [f[0] for f in fields] == ['header', 'x', 'fixed', 'dynamic', 'bounded',
                                      'short_name', 'names', 'points', 'inner', 'inners',
                                      'flag']
    # rosbags serializes a message from this definition; mcap_ros2 decodes it alike.
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    make = store.types
    inner = make['quad_test_msgs/msg/Inner'](
        d=make['builtin_interfaces/msg/Duration'](sec=3, nanosec=4), b=7, c=8)
    msg = make['quad_test_msgs/msg/Sample'](
        header=make['std_msgs/msg/Header'](
            stamp=make['builtin_interfaces/msg/Time'](sec=5, nanosec=6), frame_id='w'),
        x=2.5, fixed=np.array([1.0, 2.0, 3.0]), dynamic=np.array([-1, 2], dtype=np.int16),
        bounded=np.array([3], dtype=np.int16), short_name='abc', names=['p', 'q'],
        points=[make['geometry_msgs/msg/Point'](x=1.0, y=2.0, z=3.0)], inner=inner,
        inners=[inner, inner], flag=True)
    data = bytes(store.serialize_cdr(msg, 'quad_test_msgs/msg/Sample'))
    decoded_mcap, decoded_rosbags = decode_both('quad_test_msgs/msg/Sample', text, data)
    assert plain(decoded_mcap) == plain(decoded_rosbags)
    assert plain(decoded_mcap)['inners'][1]['d'] == {'sec': 3, 'nanosec': 4}
    assert stamp_ns_from_cdr(data) == 5 * 10**9 + 6
    assert fmt.has_leading_stamp('quad_test_msgs/msg/Sample')
    assert not fmt.has_leading_stamp('quad_test_msgs/msg/Inner')


def test_unknown_types_give_one_line_errors():
    with pytest.raises(fmt.BagFormatError, match="'geometry_msgs/Pose/x'"):
        fmt.message_definition('geometry_msgs/Pose/x')
    with pytest.raises(fmt.BagFormatError, match='no package'):
        fmt.message_definition('no_such_pkg/msg/Thing')
    with pytest.raises(fmt.BagFormatError, match='no message definition'):
        fmt.message_definition('geometry_msgs/msg/NoSuchThing')
    with pytest.raises(fmt.BagFormatError, match='not installed'):
        fmt.message_class('no_such_pkg/msg/Thing')


@pytest.mark.parametrize('type_name', STAMPED_CONTRACT_TYPES)
def test_every_stamped_contract_type_leads_with_a_stamp(type_name):
    assert fmt.has_leading_stamp(type_name)


@pytest.mark.parametrize('type_name', ['geometry_msgs/msg/Pose', 'std_msgs/msg/String',
                                       'diagnostic_msgs/msg/DiagnosticStatus']
                         + UNSTAMPED_CONTRACT_TYPES)
def test_types_without_a_leading_stamp(type_name):
    assert not fmt.has_leading_stamp(type_name)


@pytest.mark.parametrize('type_name', STAMPED_CONTRACT_TYPES)
@pytest.mark.parametrize('ns', [0, STAMP_NS, 2**31 * 10**9 - 1])
def test_stamp_from_rclpy_serialized_bytes(type_name, ns):
    assert stamp_ns_from_cdr(serialize_message(stamped(type_name, ns))) == ns


def test_stamp_respects_the_encapsulation_byte_order():
    body = struct.pack('>iI', 12, 345) + b'\x00' * 8
    assert stamp_ns_from_cdr(b'\x00\x00\x00\x00' + body) == 12 * 10**9 + 345   # CDR_BE
    assert stamp_ns_from_cdr(b'\x00\x06\x00\x00' + body) == 12 * 10**9 + 345   # CDR2_BE
    little = struct.pack('<iI', -2, 300_000_000)
    assert stamp_ns_from_cdr(b'\x00\x01\x00\x00' + little) == -1_700_000_000
    assert stamp_ns_from_cdr(b'\x00\x09\x00\x00' + b'\x08\x00\x00\x00' + little) == \
        -1_700_000_000                                          # D_CDR2_LE: DHEADER first


@pytest.mark.parametrize('data', [b'', b'\x00\x01', b'\x00\x01\x00\x00\x01\x00\x00\x00\x02',
                                  b'\x00\x03\x00\x00' + b'\x00' * 8])
def test_stamp_of_short_or_unknown_data_is_none(data):
    assert stamp_ns_from_cdr(data) is None


def test_qos_profile_in_rosbag2_version_9_form():
    profile = fmt.qos_profile_dict(3, 0, 1, 1, 2**63 - 1, 2**63 - 1, 1, 2**63 - 1, False)
    assert profile == {
        'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
        'durability': 'transient_local',
        'deadline': {'sec': 9223372036, 'nsec': 854775807},
        'lifespan': {'sec': 9223372036, 'nsec': 854775807},
        'liveliness': 'automatic',
        'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
        'avoid_ros_namespace_conventions': False}
    text = fmt.serialize_qos_profiles([profile])
    assert text.startswith('- history: unknown\n  depth: 0\n')
    assert fmt.parse_qos_profiles(text) == [profile]
    assert fmt.serialize_qos_profiles([]) == '' and fmt.parse_qos_profiles('') == []
    keep_all = fmt.qos_profile_dict(2, 0, 2, 2, 1_500_000_000, 0, 3, 0, True)
    assert (keep_all['history'], keep_all['reliability'], keep_all['durability'],
            keep_all['liveliness']) == ('keep_all', 'best_effort', 'volatile',
                                        'manual_by_topic')
    assert keep_all['deadline'] == {'sec': 1, 'nsec': 500_000_000}


def summary_of_two_topics() -> fmt.BagSummary:
    qos = fmt.qos_profile_dict(1, 10, 1, 2, 0, 0, 1, 0, False)
    return fmt.BagSummary('flight_0.mcap', [
        fmt.TopicSummary('/quad/pose', 'geometry_msgs/msg/PoseStamped', 7, [qos],
                         fmt.type_description_hash('geometry_msgs/msg/PoseStamped')),
        fmt.TopicSummary('/clock', 'rosgraph_msgs/msg/Clock', 3, [], '')],
        start_ns=1_000, end_ns=61_000, custom_data={'note': 'test'})


def test_metadata_yaml_has_what_ros2_bag_info_reads():
    info = yaml.safe_load(fmt.metadata_yaml(summary_of_two_topics()))
    assert list(info) == ['rosbag2_bagfile_information']
    info = info['rosbag2_bagfile_information']
    assert list(info) == ['version', 'storage_identifier', 'duration', 'starting_time',
                          'message_count', 'topics_with_message_count', 'compression_format',
                          'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                          'ros_distro']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['duration'] == {'nanoseconds': 60_000}
    assert info['starting_time'] == {'nanoseconds_since_epoch': 1_000}
    assert info['message_count'] == 10
    assert info['relative_file_paths'] == ['flight_0.mcap']
    assert info['files'] == [{'path': 'flight_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': 1_000},
                              'duration': {'nanoseconds': 60_000}, 'message_count': 10}]
    assert (info['compression_format'], info['compression_mode']) == ('', '')
    assert info['custom_data'] == {'note': 'test'} and info['ros_distro'] == 'jazzy'
    pose, clock = info['topics_with_message_count']
    assert pose['message_count'] == 7 and clock['message_count'] == 3
    assert list(pose['topic_metadata']) == ['name', 'type', 'serialization_format',
                                            'offered_qos_profiles', 'type_description_hash']
    assert pose['topic_metadata']['offered_qos_profiles'][0]['durability'] == 'volatile'
    assert pose['topic_metadata']['type_description_hash'] == \
        get_typestore(Stores.ROS2_JAZZY).hash_rihs01('geometry_msgs/msg/PoseStamped')
    assert clock['topic_metadata']['offered_qos_profiles'] == []
    assert yaml.safe_load(fmt.serialized_metadata(summary_of_two_topics())) == info


def test_metadata_of_an_empty_bag():
    info = fmt.bag_metadata(fmt.BagSummary('empty_0.mcap'))
    assert info['starting_time'] == {'nanoseconds_since_epoch': 2**63 - 1}
    assert info['duration'] == {'nanoseconds': 0} and info['message_count'] == 0
    assert info['custom_data'] is None


def test_write_metadata_replaces_the_file(tmp_path):
    fmt.write_metadata(tmp_path, fmt.BagSummary('a_0.mcap'))
    fmt.write_metadata(tmp_path, summary_of_two_topics())
    assert sorted(p.name for p in tmp_path.iterdir()) == ['metadata.yaml']
    assert fmt.read_metadata(tmp_path)['message_count'] == 10


@pytest.mark.parametrize('type_name', CONTRACT_TYPES)
def test_type_hash_is_the_one_rosbags_computes(type_name):
    assert fmt.type_description_hash(type_name) == \
        get_typestore(Stores.ROS2_JAZZY).hash_rihs01(type_name)
