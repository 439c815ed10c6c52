"""
Mission progress that outlives the waypoint manager: which waypoints were detected, when.

A DDS history (TRANSIENT_LOCAL) dies with the process that published it, so a restarted
waypoint manager could not learn from the graph how far the mission got. With the parameter
``progress_file`` set, the node writes the progress after every detection (atomically: a
temporary file renamed over the old one, so a kill never leaves half a file) and a restarted
node resumes from it. The file names the mission it belongs to (waypoints and lambda); a file
of another mission is refused. No rclpy import.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import os
from pathlib import Path
from typing import Any

from quad_common.params import ConfigError, ParamSpec
from quad_common.shared_params import PEER_TIMEOUT
from waypoint_manager.waypoint_sequence import (
    WAYPOINT_PARAMS, WaypointConfig, WaypointSequencer)
import yaml

PROGRESS_FILE = ParamSpec(
    'progress_file', '', '',
    'file the mission progress is kept in, so that a restarted node resumes it ('
    "'': not kept; run_mission.sh sets <run>/mission_progress.yaml)", 'ours', kind=str)

STATUS_CONSUMERS = ParamSpec(
    'status_consumers', [], '',
    'nodes whose subscriptions to /waypoints/active and /mission/status must be matched '
    'before the first tick is judged (an external plant that waits for them in lockstep)',
    'ours', kind=str, length=0)

WAYPOINT_NODE_PARAMS = WAYPOINT_PARAMS + (PROGRESS_FILE, STATUS_CONSUMERS, PEER_TIMEOUT)
"""Every parameter of ``waypoint_manager_node``: the mission's, then where progress is kept,
who must hear the first tick, and when a missing state is named."""


@dataclass(frozen=True)
class MissionProgress:
    """Detections so far: tick k_j of each detected waypoint, completion tick or None."""

    waypoints: list[float]      # the mission, flat x1 y1 z1 ... (m)
    detection_radius: float     # lambda (m)
    detection_ticks: list[int]
    complete_tick: int | None

    @classmethod
    def of(cls, sequencer: WaypointSequencer) -> 'MissionProgress':
        config = sequencer.config
        return cls(config.waypoints.reshape(-1).tolist(), config.detection_radius,
                   list(sequencer.detection_ticks), sequencer.complete_tick)

    @property
    def judged_through(self) -> int:
        """Return the last tick whose judgement this progress holds (-1: none yet)."""
        done = [] if self.complete_tick is None else [self.complete_tick]
        ticks = self.detection_ticks + done
        return max(ticks, default=-1)

    def belongs_to(self, config: WaypointConfig) -> bool:
        return (self.waypoints == config.waypoints.reshape(-1).tolist()
                and math.isclose(self.detection_radius, config.detection_radius))

    def restore(self, sequencer: WaypointSequencer) -> None:
        """Put this progress into a fresh sequencer of the same mission."""
        q = len(sequencer.config.waypoints)
        sequencer.detection_ticks = list(self.detection_ticks)
        sequencer.active_index = min(len(self.detection_ticks), q - 1)
        sequencer.complete_tick = self.complete_tick

    def save(self, path: Path) -> None:
        """Write atomically (temporary file, fsync, rename)."""
        text = yaml.safe_dump({'waypoints': self.waypoints,
                               'detection_radius': self.detection_radius,
                               'detection_ticks': self.detection_ticks,
                               'complete_tick': self.complete_tick}, sort_keys=False)
        temporary = path.with_name(path.name + '.tmp')
        with open(temporary, 'w', encoding='utf-8') as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)


def load_progress(path: Path, config: WaypointConfig) -> MissionProgress | None:
    """
    Return the progress kept in ``path`` for this mission, None if there is no file yet.

    Raises :class:`ConfigError` (one line naming the file) for an unreadable or malformed
    file, or one that belongs to another mission.
    """
    try:
        text = path.read_text(encoding='utf-8')
    except FileNotFoundError:
        return None
    except OSError as err:
        raise ConfigError(f'progress_file {path}: cannot read it ({err.strerror})') from None
    try:
        data: Any = yaml.safe_load(text)
        progress = MissionProgress(
            [float(v) for v in data['waypoints']], float(data['detection_radius']),
            [int(k) for k in data['detection_ticks']],
            None if data['complete_tick'] is None else int(data['complete_tick']))
    except (yaml.YAMLError, TypeError, KeyError, ValueError):
        raise ConfigError(f'progress_file {path}: malformed (expected waypoints, '
                          f'detection_radius, detection_ticks, complete_tick)') from None
    q = len(config.waypoints)
    if not progress.belongs_to(config):
        raise ConfigError(f'progress_file {path}: holds the progress of another mission '
                          f'(other waypoints or detection_radius); remove it to start afresh')
    ticks = progress.detection_ticks
    complete_early = progress.complete_tick is not None and len(ticks) != q
    if len(ticks) > q or ticks != sorted(ticks) or complete_early:
        raise ConfigError(f'progress_file {path}: malformed (detection ticks {ticks} do not fit '
                          f'a mission of {q} waypoints)')
    return progress
