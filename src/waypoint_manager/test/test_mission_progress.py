"""Mission progress kept in a file: a restarted waypoint manager resumes where it was."""

import numpy as np
import pytest
from quad_common.params import ConfigError
from waypoint_manager.mission_progress import load_progress, MissionProgress
from waypoint_manager.waypoint_sequence import WaypointConfig, WaypointSequencer

POINTS = [0.0, 0.0, 1.0, 1.0, 0.0, 1.0]


def config(points=POINTS, radius=0.5):
    return WaypointConfig.from_params({'waypoints': points, 'detection_radius': radius})


def flown_sequencer():
    sequencer = WaypointSequencer(config())
    sequencer.judge(7, np.array([0.0, 0.0, 0.9]), np.zeros(3))   # w1 detected at k = 7
    return sequencer


def test_saved_progress_restores_the_sequencer(tmp_path):
    path = tmp_path / 'progress.yaml'
    MissionProgress.of(flown_sequencer()).save(path)
    progress = load_progress(path, config())
    restored = WaypointSequencer(config())
    progress.restore(restored)
    assert restored.detection_ticks == [7]
    assert restored.active_index == 1 and not restored.complete
    assert progress.judged_through == 7
    assert not (tmp_path / 'progress.yaml.tmp').exists()   # written by rename


def test_no_file_yet_means_a_fresh_mission(tmp_path):
    assert load_progress(tmp_path / 'none.yaml', config()) is None


@pytest.mark.parametrize('text, message', [
    ('{{{', 'malformed (expected waypoints, detection_radius'),
    ('waypoints: [0, 0, 1]\n', 'malformed (expected waypoints'),
    (f'waypoints: {POINTS}\ndetection_radius: 0.5\ndetection_ticks: [9, 3]\n'
     'complete_tick: null\n', 'malformed (detection ticks [9, 3] do not fit'),
    (f'waypoints: {POINTS}\ndetection_radius: 0.5\ndetection_ticks: [3]\n'
     'complete_tick: 9\n', 'do not fit a mission of 2 waypoints'),
    ('waypoints: [5, 5, 5]\ndetection_radius: 0.5\ndetection_ticks: []\ncomplete_tick: null\n',
     'holds the progress of another mission'),
])
def test_a_bad_or_foreign_file_is_refused_naming_it(tmp_path, text, message):
    path = tmp_path / 'progress.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_progress(path, config())
    assert str(err.value).startswith(f'progress_file {path}: ')
    assert message in str(err.value) and '\n' not in str(err.value)


def test_progress_of_a_complete_mission_is_judged_through_completion(tmp_path):
    progress = MissionProgress(POINTS, 0.5, [3, 8], 20)
    assert progress.judged_through == 20
    restored = WaypointSequencer(config())
    progress.restore(restored)
    assert restored.active_index == 1 and restored.complete_tick == 20
