"""WaypointSequencerBatch: each row judges as a single WaypointSequencer fed that row."""

import numpy as np
from waypoint_manager.waypoint_sequence import (
    WaypointConfig, WaypointSequencer, WaypointSequencerBatch)


def test_batch_rows_detect_and_complete_as_single_sequencers():
    config = WaypointConfig.from_params({'waypoints': [0.0, 0.0, 1.0, 1.0, 0.0, 1.0],
                                         'settle_time': 0.3})
    rng = np.random.default_rng(6)
    n = 8
    batch = WaypointSequencerBatch(config, n)
    singles = [WaypointSequencer(config) for _ in range(n)]
    positions = np.zeros((n, 3))
    speed = rng.uniform(0.5, 2.0, n)
    for k in range(200):
        # each row walks to its active waypoint at its own pace, with noise, then hovers
        step = batch.active_waypoint - positions
        distance = np.linalg.norm(step, axis=1)[:, None]
        move = np.where(distance > 0.05, step / np.maximum(distance, 1e-9) * 0.05 * speed[:, None],
                        step)
        positions = positions + move + rng.normal(0.0, 0.01, (n, 3))
        velocities = np.where(rng.random((n, 1)) < 0.8, 0.01, 0.3) * rng.normal(size=(n, 3))
        detected = batch.judge(k, positions, velocities)
        for i, single in enumerate(singles):
            assert detected[i] == single.judge(k, positions[i], velocities[i]), (i, k)
            assert batch.active_index[i] == single.active_index
    for i, single in enumerate(singles):
        ticks = [int(t) for t in batch.detection_ticks[i] if t >= 0]
        assert ticks == single.detection_ticks
        assert (None if batch.complete_tick[i] < 0 else batch.complete_tick[i]) == \
            single.complete_tick
    assert batch.complete.sum() > 1 and len(set(batch.complete_tick.tolist())) > 1
