"""
System tests of the node graph: scripts/run_mission.sh with real processes and real DDS.

One module-scoped set of flights serves every test: the paper mission twice with seed 3
(determinism), once more with every node in one process and once with each in its own
(``--compose stack`` and ``none``: the same flight however the nodes are composed into
processes), and the offline runner with seed 3 (the graph must be that runner split across
nodes).
"""

from __future__ import annotations

from pathlib import Path
import subprocess

from mcap_bag.bag_reading import read_topics
from mission_analysis.flight_record import from_bag, from_history
from mission_analysis.metrics import compute_metrics
import numpy as np
import pytest
from quad_common import topics
from quad_common.params import load_params_file, node_values
from quad_common.rotations import rotate
from quad_sim.plant_params import PlantConfig
from quad_sim.sim_run_params import SimRunConfig
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
from support.environment import caller_environment
import yaml

SEED = '3'
PAPER_WAYPOINTS = np.array([[0, 0, 3], [3, 0, 3], [3, 3, 3], [6, 3, 3], [6, 3, 0]], float)
DETECTION_RADIUS = 0.5      # m, Table 2
_SIM = node_values(load_params_file(Path(__file__).resolve().parents[1]
                                    / 'config/paper_mission.yaml'), 'quad_sim_node')
STATE_STEP_NS = PlantConfig.from_params(_SIM).attitude_step_ns   # /quad/odometry, the PD
RATES = SimRunConfig.from_params(_SIM)   # the periods of /quad/pose, /quad/twist, /clock
EXPECTED_FRAMES = {
    topics.ODOMETRY: topics.WORLD_FRAME, topics.GROUND_TRUTH: topics.WORLD_FRAME,
    topics.POSE: topics.WORLD_FRAME, topics.TWIST: topics.WORLD_FRAME,
    topics.WIND: topics.WORLD_FRAME, topics.ACTIVE_WAYPOINT: topics.WORLD_FRAME,
    topics.PATH: topics.WORLD_FRAME, topics.MISSION_STATUS: topics.WORLD_FRAME,
    topics.ATTITUDE_SETPOINT: topics.WORLD_FRAME, topics.THRUST_SETPOINT: topics.BODY_FRAME,
    topics.SLIDING_SURFACE: topics.WORLD_FRAME, topics.CONTROL_INPUT: topics.WORLD_FRAME,
    topics.WRENCH_COMMAND: topics.BODY_FRAME,
}


def fly(repo_root: Path, out: Path, *options: str) -> subprocess.CompletedProcess:
    env = caller_environment()
    env.pop('ROS_DOMAIN_ID', None)  # the script picks a free one of its own
    result = subprocess.run([str(repo_root / 'scripts/run_mission.sh'), '--seed', SEED,
                             '--out', str(out), *options], capture_output=True, text=True,
                            env=env, timeout=600)
    if result.returncode != 0:
        logs = ''.join(f'\n--- {log.name}\n{log.read_text()[-3000:]}'
                       for log in sorted((out / 'logs').glob('*.log')))
        pytest.fail(f'run_mission.sh exited {result.returncode}\n{result.stdout}\n'
                    f'{result.stderr}{logs}')
    return result


@pytest.fixture(scope='module')
def flights(repo_root, ros_executable, tmp_path_factory):
    base = tmp_path_factory.mktemp('graph')
    first = fly(repo_root, base / 'first')
    fly(repo_root, base / 'second')
    for way in ('stack', 'none'):
        fly(repo_root, base / way, '--compose', way)
    offline = subprocess.run(
        [str(ros_executable('mission_runner', 'offline_runner')), '--config',
         str(repo_root / 'config/paper_mission.yaml'), '--seed', SEED, '--out',
         str(base / 'offline')], capture_output=True, text=True, timeout=300)
    assert offline.returncode == 0, offline.stderr
    return {'first': base / 'first', 'second': base / 'second', 'stack': base / 'stack',
            'none': base / 'none', 'offline': base / 'offline', 'stdout': first.stdout}


@pytest.fixture(scope='module')
def first_bag(flights):
    return read_topics(flights['first'] / 'bag')


def poses(recorded) -> tuple[np.ndarray, np.ndarray]:
    """Stamps and positions of every state: /quad/odometry, every attitude step."""
    rows = recorded[topics.ODOMETRY]
    stamps = np.array([r.log_time_ns for r in rows], dtype=np.int64)
    positions = np.array([[r.message.pose.pose.position.x, r.message.pose.pose.position.y,
                           r.message.pose.pose.position.z] for r in rows])
    return stamps, positions


def test_mission_completes_with_five_waypoints_in_order(flights, first_bag):
    assert 'mission COMPLETED' in flights['stdout']
    actives = []
    for r in first_bag[topics.ACTIVE_WAYPOINT]:
        point = [r.message.point.x, r.message.point.y, r.message.point.z]
        if not actives or actives[-1] != point:
            actives.append(point)
    np.testing.assert_array_equal(actives, PAPER_WAYPOINTS)
    status = first_bag[topics.MISSION_STATUS][-1].message.status[0]
    assert {kv.key: kv.value for kv in status.values}['complete'] == 'true'
    _, positions = poses(first_bag)
    assert np.linalg.norm(positions[-1] - PAPER_WAYPOINTS[-1]) <= DETECTION_RADIUS
    assert positions[-1][2] < 0.05  # landed: within 5 cm of the ground at w5 (z = 0)


def test_every_contract_topic_with_its_type_and_frame(first_bag):
    assert set(first_bag) >= set(topics.TOPIC_TYPES)
    for topic, type_name in topics.TOPIC_TYPES.items():
        assert {r.type_name for r in first_bag[topic]} == {type_name}, topic
        if topic in EXPECTED_FRAMES:
            frames = {r.message.header.frame_id for r in first_bag[topic]}
            assert frames == {EXPECTED_FRAMES[topic]}, topic
    thrust = first_bag[topics.THRUST_SETPOINT]
    assert all(r.message.vector.x == 0.0 and r.message.vector.y == 0.0 for r in thrust)
    for topic in (topics.ODOMETRY, topics.GROUND_TRUTH):   # REP-105: the twist in base_link
        assert {r.message.child_frame_id for r in first_bag[topic]} == {topics.BODY_FRAME}


def test_odometry_twist_is_the_body_frame_twist(first_bag):
    """
    /quad/odometry's linear twist is /quad/twist's world velocity seen from the body (R(q)^T v).

    Its angular twist the same body rates, at every observed state.
    """
    odometry = {r.log_time_ns: r.message for r in first_bag[topics.ODOMETRY]}
    for pose, twist in zip(first_bag[topics.POSE], first_bag[topics.TWIST]):
        state = odometry[twist.log_time_ns]
        q = state.pose.pose.orientation
        np.testing.assert_array_equal([q.x, q.y, q.z, q.w], [
            pose.message.pose.orientation.x, pose.message.pose.orientation.y,
            pose.message.pose.orientation.z, pose.message.pose.orientation.w])
        body = [state.twist.twist.linear.x, state.twist.twist.linear.y,
                state.twist.twist.linear.z]
        world = [twist.message.twist.linear.x, twist.message.twist.linear.y,
                 twist.message.twist.linear.z]
        # 1e-12 m/s: one rotation and back, rounding only (speeds below 1 m/s)
        np.testing.assert_allclose(rotate(np.array([q.x, q.y, q.z, q.w]), body), world,
                                   rtol=0, atol=1e-12)
        rates = state.twist.twist.angular, twist.message.twist.angular
        assert [[w.x, w.y, w.z] for w in rates][0] == [[w.x, w.y, w.z] for w in rates][1]


def test_stamps_follow_the_contract(first_bag):
    stamps, _ = poses(first_bag)
    assert stamps[0] == 0
    np.testing.assert_array_equal(np.diff(stamps), STATE_STEP_NS)  # no gap, no duplicate
    wrench = np.array([r.log_time_ns for r in first_bag[topics.WRENCH_COMMAND]])
    np.testing.assert_array_equal(wrench, stamps)  # one command per state, same stamp
    for topic, period in ((topics.CLOCK, RATES.clock_period_ns),
                          (topics.POSE, RATES.observation_period_ns),
                          (topics.TWIST, RATES.observation_period_ns),
                          (topics.GROUND_TRUTH, RATES.observation_period_ns)):
        got = np.array([r.log_time_ns for r in first_bag[topic]])
        np.testing.assert_array_equal(got, stamps[stamps % period == 0], err_msg=topic)
    ticks = stamps[stamps % 100_000_000 == 0]
    for topic in (topics.ACTIVE_WAYPOINT, topics.ATTITUDE_SETPOINT, topics.THRUST_SETPOINT,
                  topics.SLIDING_SURFACE, topics.CONTROL_INPUT, topics.MISSION_STATUS):
        got = np.array([r.log_time_ns for r in first_bag[topic]])
        np.testing.assert_array_equal(got, ticks, err_msg=topic)
    for r in first_bag[topics.ODOMETRY]:  # log time is the header stamp (sim time)
        stamp = r.message.header.stamp
        assert r.log_time_ns == stamp.sec * 1_000_000_000 + stamp.nanosec


@pytest.mark.parametrize('other', ['second', 'stack', 'none'])
def test_same_seed_gives_identical_poses(flights, first_bag, other):
    second = read_topics(flights[other] / 'bag', [topics.ODOMETRY])
    stamps_a, positions_a = poses(first_bag)
    stamps_b, positions_b = poses(second)
    np.testing.assert_array_equal(stamps_a, stamps_b)
    np.testing.assert_array_equal(positions_a, positions_b)
    quat_a = [(r.message.pose.pose.orientation.x, r.message.pose.pose.orientation.w)
              for r in first_bag[topics.ODOMETRY]]
    quat_b = [(r.message.pose.pose.orientation.x, r.message.pose.pose.orientation.w)
              for r in second[topics.ODOMETRY]]
    assert quat_a == quat_b


def test_graph_matches_the_offline_runner(flights, first_bag):
    history = np.load(flights['offline'] / 'history.npz')
    stamps, positions = poses(first_bag)
    np.testing.assert_array_equal(stamps, history['step_time_ns'])
    # 1e-9 m: the bound; the graph runs the same float operations in the same order.
    np.testing.assert_allclose(positions, history['step_position'], rtol=0, atol=1e-9)
    wind = np.array([[r.message.vector.x, r.message.vector.y, r.message.vector.z]
                     for r in first_bag[topics.WIND]])
    draws = history['step_time_ns'] % PlantConfig.from_params(_SIM).wind_period_ns == 0
    np.testing.assert_allclose(wind, history['step_wind_force'][draws], rtol=0, atol=0)


def test_rosbags_reads_every_message(flights, first_bag):
    typestore = get_typestore(Stores.ROS2_JAZZY)
    counts: dict[str, int] = {}
    with AnyReader([flights['first'] / 'bag'], default_typestore=typestore) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    assert counts == {topic: len(rows) for topic, rows in first_bag.items()}


def test_other_observation_and_clock_rates_fly_the_same_mission(flights, repo_root, tmp_path):
    """
    /quad/pose and /quad/twist at 20 Hz, /clock at 25 Hz: every node acts on stamps.

    So the flight is the offline runner's to 1e-9 m at every step, and each stream keeps its
    period.
    """
    sections = yaml.safe_load((repo_root / 'config/paper_mission.yaml').read_text())
    sections['quad_sim_node']['ros__parameters'].update(observation_rate=20.0, clock_rate=25.0)
    config = tmp_path / 'rates.yaml'
    config.write_text(yaml.safe_dump(sections))
    fly(repo_root, tmp_path / 'run', '--config', str(config))
    recorded = read_topics(tmp_path / 'run' / 'bag')
    stamps, positions = poses(recorded)
    history = np.load(flights['offline'] / 'history.npz')
    np.testing.assert_array_equal(stamps, history['step_time_ns'])
    np.testing.assert_allclose(positions, history['step_position'], rtol=0, atol=1e-9)
    for topic, period in ((topics.CLOCK, 40_000_000), (topics.POSE, 50_000_000),
                          (topics.TWIST, 50_000_000)):
        got = np.array([r.log_time_ns for r in recorded[topic]])
        np.testing.assert_array_equal(got, stamps[stamps % period == 0], err_msg=topic)


def test_a_noisy_delayed_graph_flies_the_offline_runners_measurements(ros_executable, repo_root,
                                                                      tmp_path):
    """
    Every measurement option on, /quad/pose and /quad/twist one 20 ms observation late.

    The graph is the offline runner at every step to 1e-9 m (the true positions on
    /quad/odometry and /quad/ground_truth), the guidance read the runner's measurements (the
    pose at the ticks) and the PD its noisy odometry; the wind is the seed's. 50 Hz: a
    delay of one observation (20 ms) is within the law's latency margin (docs/realtime.md),
    so the mission completes.
    """
    sections = yaml.safe_load((repo_root / 'config/paper_mission.yaml').read_text())
    sections['quad_sim_node']['ros__parameters'].update(
        observation_rate=50.0, measurement_delay=1, position_noise_std=[0.01, 0.01, 0.005],
        velocity_noise_std=[0.02, 0.02, 0.01], position_bias_std=[0.01, 0.01, 0.02],
        position_bias_time_constant=20.0, velocity_bias_std=[0.0, 0.0, 0.005],
        attitude_noise_std=[0.002, 0.002, 0.004], body_rate_noise_std=[0.01, 0.01, 0.01])
    config = tmp_path / 'noisy.yaml'
    config.write_text(yaml.safe_dump(sections))
    fly(repo_root, tmp_path / 'run', '--config', str(config))
    offline = subprocess.run(
        [str(ros_executable('mission_runner', 'offline_runner')), '--config', str(config),
         '--seed', SEED, '--out', str(tmp_path / 'offline')], capture_output=True, text=True,
        timeout=300)
    assert offline.returncode == 0, offline.stderr
    history = np.load(tmp_path / 'offline' / 'history.npz')
    recorded = read_topics(tmp_path / 'run' / 'bag')
    stamps, positions = poses(recorded)
    np.testing.assert_array_equal(stamps, history['step_time_ns'])
    # 1e-9 m: the bound, as for the noise-free graph above
    np.testing.assert_allclose(positions, history['step_position'], rtol=0, atol=1e-9)
    read = [[getattr(r.message.pose.pose.orientation, c) for c in 'xyzw']
            for r in recorded[topics.ODOMETRY]]
    np.testing.assert_allclose(read, history['step_measured_quaternion'], rtol=0, atol=1e-9)
    assert np.abs(np.array(read) - history['step_quaternion']).max() > 1e-4   # noise on
    ticks = history['tick_time_ns']
    pose = {r.log_time_ns: r.message.pose.position for r in recorded[topics.POSE]}
    twist = {r.log_time_ns: r.message.twist.linear for r in recorded[topics.TWIST]}
    for name, stream in (('position', pose), ('velocity', twist)):
        got = [[getattr(stream[t], c) for c in 'xyz'] for t in ticks]
        np.testing.assert_allclose(got, history[f'tick_measured_{name}'], rtol=0, atol=1e-9,
                                   err_msg=name)
    truth = recorded[topics.GROUND_TRUTH]
    truth_t = np.array([r.log_time_ns for r in truth])
    np.testing.assert_array_equal(truth_t, stamps[stamps % 20_000_000 == 0])
    true_positions = [[getattr(r.message.pose.pose.position, c) for c in 'xyz'] for r in truth]
    np.testing.assert_allclose(true_positions, history['step_position'][stamps % 20_000_000 == 0],
                               rtol=0, atol=1e-9)
    wind = np.array([[r.message.vector.x, r.message.vector.y, r.message.vector.z]
                     for r in recorded[topics.WIND]])
    draws = history['step_time_ns'] % PlantConfig.from_params(_SIM).wind_period_ns == 0
    np.testing.assert_array_equal(wind, history['step_wind_force'][draws])
    # the flight records: what the guidance read and the truth, from the bag as offline
    bag_record = from_bag(tmp_path / 'run' / 'bag', config)
    offline_record = from_history(tmp_path / 'offline' / 'history.npz', config)
    for name in ('measured_position', 'measured_velocity', 'true_position', 'true_velocity',
                 'position', 'velocity'):
        # 1e-9: the flights' bound; the velocities rotated through the odometry's or the
        # ground truth's attitude and back (rounding, 1e-16 of a speed below 2 m/s)
        np.testing.assert_allclose(getattr(bag_record, name), getattr(offline_record, name),
                                   rtol=0, atol=1e-9, err_msg=name)
    assert np.abs(bag_record.measured_position - bag_record.true_position).max() > 1e-3
    # analyze's two bands (the guidance's s_k, the true state's) the same from either record
    graph_metrics, offline_metrics = compute_metrics(bag_record), compute_metrics(offline_record)
    assert graph_metrics['problems'] == offline_metrics['problems'] == []
    for key in ('sliding_band', 'sliding_band_true'):
        for axis in 'xyz':
            got, want = graph_metrics[key][axis], offline_metrics[key][axis]
            assert got['inside'] == want['inside'] and got['ticks'] == want['ticks'], key
            # 1e-9 m of s over delta_d >= 0.01575 m: below 1e-7 in the ratio
            assert abs(got['max_ratio'] - want['max_ratio']) < 1e-7, key
    assert graph_metrics['sliding_band_true'] != graph_metrics['sliding_band']   # noise on
