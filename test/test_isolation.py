"""Two missions flown at the same time on one machine do not see each other's topics."""

from __future__ import annotations

import subprocess

from mcap_bag.bag_reading import read_topics
import numpy as np
from quad_common import topics
from support.environment import caller_environment


def test_parallel_missions_stay_apart(repo_root, ros_executable, tmp_path):
    env = caller_environment()
    env.pop('ROS_DOMAIN_ID', None)  # each script picks a free domain of its own
    runs = {seed: subprocess.Popen([str(repo_root / 'scripts/run_mission.sh'), '--seed', seed,
                                    '--out', str(tmp_path / f'run{seed}')],
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                   env=env)
            for seed in ('11', '12')}
    outputs = {seed: run.communicate(timeout=600)[0] for seed, run in runs.items()}
    domains = set()
    for seed, run in runs.items():
        assert run.returncode == 0, outputs[seed]
        domains.add(outputs[seed].split('domain ', 1)[1].split(',', 1)[0])
        offline = tmp_path / f'offline{seed}'
        subprocess.run([str(ros_executable('mission_runner', 'offline_runner')), '--config',
                        str(repo_root / 'config/paper_mission.yaml'), '--seed', seed, '--out',
                        str(offline)], check=True, capture_output=True, timeout=300)
        history = np.load(offline / 'history.npz')
        states = read_topics(tmp_path / f'run{seed}' / 'bag',
                             [topics.ODOMETRY])[topics.ODOMETRY]
        stamps = np.array([r.log_time_ns for r in states])
        positions = np.array([[r.message.pose.pose.position.x, r.message.pose.pose.position.y,
                               r.message.pose.pose.position.z] for r in states])
        # Each bag holds exactly its own flight: one state per step, equal to its seed's
        # offline run (1e-9 m, the graph-vs-offline bound); a message of the other run
        # would add stamps or break the equality.
        np.testing.assert_array_equal(stamps, history['step_time_ns'])
        np.testing.assert_allclose(positions, history['step_position'], rtol=0, atol=1e-9)
    assert len(domains) == 2
