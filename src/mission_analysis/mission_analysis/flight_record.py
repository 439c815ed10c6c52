"""
One flight as numpy arrays, loaded from a node-graph bag or an offline runner's history.

Units: SI (m, m/s, m/s^2, N, rad), times as integer ns of sim time. Frames: world S_G (ENU,
z up); quaternions ``[x, y, z, w]`` rotate body vectors into S_G (R(q) = D^T of eq. 2).

Per state (every attitude step: /quad/odometry in a bag): t, r_G, r_G dot, attitude (r_G and
r_G dot are the true ones; in a bag with the simulator's odometry noise on, the attitude is
the one the PD read). Per guidance tick k (t = k T): the active waypoint w_j after the tick's
judgement (eq. 19), s_k (eq. 12), s_bar_k (eq. 21), u_k (eq. 23, before any limit), the
applied u after the configured limits, |F_bar| and the attitude setpoint (Section 3.5); the
position and velocity the guidance and the waypoint manager read (/quad/pose, /quad/twist:
measured, with the simulator's measurement options; a tick whose message the bag lost takes
the tick's state) and the true ones (/quad/ground_truth; in a bag without it, the tick's
state). Wind samples: F_G^d (eq. 1) at each draw. Plus the mission the flight was
configured with (:class:`Mission`).

:func:`from_bag` and :func:`from_history` give the same record for the same seed (a system
test checks it); what the bag does not carry is recomputed exactly as the guidance did it.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
from pathlib import Path

from mission_analysis.bag_messages import BagArrays, read_bag_arrays
from mission_analysis.phases import reaching_reference
from mission_runner.mission_config import MissionConfig
import numpy as np
from quad_common import topics
from quad_common.rotations import rotate
from smc_guidance.guidance_law import SmcGuidance


class RecordError(ValueError):
    """The input cannot make a flight record; ``str(err)`` is one line saying why."""


@dataclass(frozen=True)
class Mission:
    """What the flight was configured with (the config file the run flew)."""

    waypoints: np.ndarray             # (q, 3) m, w_1..w_q (Section 3.3)
    start_position: np.ndarray        # (3,) m, w_0: where the vehicle starts (at rest)
    detection_radius: float           # m, lambda (eq. 19)
    sampling_time: float              # s, T (eqs. 6-10)
    sampling_period_ns: int           # ns, T
    convergence_steps: np.ndarray     # (3,) samples of T, tau (eq. 21)
    delta_d: np.ndarray               # (3,) m, eq. 18
    d_0: np.ndarray                   # (3,) m, eq. 17
    disturbance_force_min: np.ndarray  # (3,) N, F^d_min the guidance assumes (eq. 3)
    disturbance_force_max: np.ndarray  # (3,) N, F^d_max the guidance assumes (eq. 3)
    wind_force_min: np.ndarray        # (3,) N, the plant's wind truncation bounds
    wind_force_max: np.ndarray        # (3,) N
    wind_period_ns: int               # ns, how long each wind draw is held
    mass: float                       # kg, the guidance's model mass (eq. 5)
    gravity: float                    # m/s^2, g of g_G = [0, 0, -g]
    control_input_limit: np.ndarray   # (3,) m/s^2, |u_i| bound, 0 = none
    max_tilt: float                   # rad, tilt bound of F_bar, 0 = none
    thrust_min: float                 # N, lower bound of |F_bar|, 0 = none
    thrust_max: float                 # N, upper bound of |F_bar|, 0 = none
    settle_speed: float               # m/s, completion rule of the waypoint manager
    settle_time: float                # s

    @classmethod
    def from_config(cls, config: MissionConfig) -> 'Mission':
        g = config.guidance
        bounds = SmcGuidance(g).bounds
        return cls(
            waypoints=np.array(config.waypoints.waypoints, dtype=float),
            start_position=np.array(config.plant.initial_position, dtype=float),
            detection_radius=float(config.waypoints.detection_radius),
            sampling_time=float(g.sampling_time), sampling_period_ns=config.sampling_period_ns,
            convergence_steps=np.array(g.convergence_steps, dtype=int),
            delta_d=np.array(bounds.delta_d, dtype=float), d_0=np.array(bounds.d_0, dtype=float),
            disturbance_force_min=np.array(g.disturbance_force_min, dtype=float),
            disturbance_force_max=np.array(g.disturbance_force_max, dtype=float),
            wind_force_min=np.array(config.plant.wind_force_min, dtype=float),
            wind_force_max=np.array(config.plant.wind_force_max, dtype=float),
            wind_period_ns=int(config.plant.wind_period_ns),
            mass=float(g.mass), gravity=float(g.gravity),
            control_input_limit=np.array(g.control_input_limit, dtype=float),
            max_tilt=float(g.max_tilt), thrust_min=float(g.thrust_min),
            thrust_max=float(g.thrust_max), settle_speed=float(config.waypoints.settle_speed),
            settle_time=float(config.waypoints.settle_time))

    @classmethod
    def from_file(cls, config_path: str | Path) -> 'Mission':
        """Load and validate a mission parameter file (raises ConfigError, one line)."""
        return cls.from_config(MissionConfig.from_file(config_path))

    @property
    def has_limits(self) -> bool:
        return bool(np.any(self.control_input_limit > 0.0) or self.max_tilt > 0.0
                    or self.thrust_min > 0.0 or self.thrust_max > 0.0)


@dataclass
class FlightRecord:
    """A flight's time histories and its mission (module docstring for units and frames)."""

    mission: Mission
    state_t_ns: np.ndarray             # (n,) int64 ns
    position: np.ndarray               # (n, 3) m, r_G
    velocity: np.ndarray               # (n, 3) m/s, in S_G
    quaternion: np.ndarray             # (n, 4) [x, y, z, w]
    tick_t_ns: np.ndarray              # (m,) int64 ns, = k T
    tick_k: np.ndarray                 # (m,) int64
    active_index: np.ndarray           # (m,) 0-based j - 1 of the active w_j after judging
    active_waypoint: np.ndarray        # (m, 3) m
    sliding_surface: np.ndarray        # (m, 3) m, s_k (eq. 12)
    reaching_reference: np.ndarray     # (m, 3) m, s_bar_k (eq. 21)
    control_input: np.ndarray          # (m, 3) m/s^2, u_k (eq. 23), before limits
    applied_control_input: np.ndarray  # (m, 3) m/s^2, after the configured limits
    thrust: np.ndarray                 # (m,) N, |F_bar|
    attitude_setpoint: np.ndarray      # (m, 4) [x, y, z, w]
    measured_position: np.ndarray      # (m, 3) m, r_G as the guidance read it
    measured_velocity: np.ndarray      # (m, 3) m/s, r_G dot as the guidance read it
    true_position: np.ndarray          # (m, 3) m, the true r_G at the tick
    true_velocity: np.ndarray          # (m, 3) m/s, the true r_G dot at the tick
    wind_t_ns: np.ndarray              # (w,) int64 ns
    wind_force: np.ndarray             # (w, 3) N, F_G^d
    status_known: bool                 # the flight's own mission status is in the record
    status_complete_ns: int | None     # when that status said complete (None: never)
    source: str                        # where it came from (path)
    problems: tuple[str, ...] = ()     # what could not be read, one line each

    @classmethod
    def from_bag(cls, bag_dir: str | Path, config_path: str | Path) -> 'FlightRecord':
        return from_bag(bag_dir, config_path)

    @classmethod
    def from_history(cls, npz_path: str | Path, config_path: str | Path) -> 'FlightRecord':
        return from_history(npz_path, config_path)

    def tick_state_index(self) -> np.ndarray:
        """For every tick, the index of the state with the same stamp (the judged state)."""
        index = np.searchsorted(self.state_t_ns, self.tick_t_ns)
        index = np.minimum(index, max(len(self.state_t_ns) - 1, 0))
        if len(self.state_t_ns) == 0 or np.any(self.state_t_ns[index] != self.tick_t_ns):
            raise RecordError('a guidance tick has no state with its stamp')
        return index


def applied_from_setpoints(thrust: np.ndarray, attitude: np.ndarray, mass: float,
                           gravity: float) -> np.ndarray:
    """
    Return the applied u: the command the limits let through, m/s^2, (m, 3).

    u = F/m + g_G (eq. 5, g_G = [0, 0, -g]) with F = |F_bar| R(q) e_z (Section 3.5).
    """
    x, y, z, w = np.asarray(attitude, dtype=float).reshape(-1, 4).T
    body_z = np.column_stack([2.0 * (x * z + y * w), 2.0 * (y * z - x * w),
                              1.0 - 2.0 * (x * x + y * y)])
    force = np.asarray(thrust, dtype=float).reshape(-1, 1) * body_z
    return force / mass + np.array([0.0, 0.0, -gravity])


def _active_indices(points: np.ndarray, t_ns: np.ndarray, waypoints: np.ndarray) -> np.ndarray:
    """
    0-based index of each recorded active waypoint, following the mission's order (eq. 19).

    ``points`` (n, 3) are the recorded /waypoints/active points, NaN rows where a tick has
    none (they keep the previous index, to be inferred by :func:`_infer_missing_active`).
    """
    index = np.zeros(len(points), dtype=int)
    j = 0
    for n, point in enumerate(points):
        if np.isnan(point).any():
            index[n] = j
            continue
        if not np.array_equal(point, waypoints[j]):
            if n > 0 and j + 1 < len(waypoints) and np.array_equal(point, waypoints[j + 1]):
                j += 1
            else:
                raise RecordError(
                    f'{topics.ACTIVE_WAYPOINT} at {t_ns[n] / 1e9:.2f} s is {point.tolist()}, '
                    f'not w{j + 1 + (n > 0)} of the config\'s mission '
                    f'{waypoints.tolist()}: does the config belong to this flight?')
        index[n] = j
    return index


def _infer_missing_active(index: np.ndarray, missing: np.ndarray, positions: np.ndarray,
                          mission: Mission) -> np.ndarray:
    """
    Fill the ticks without a recorded active waypoint with the waypoint manager's rule.

    (eq. 19) applied to their states: w_j stays active unless the state is inside its sphere, then
    w_{j+1} (w_q stays active for good).
    """
    index = index.copy()
    last = len(mission.waypoints) - 1
    for n in np.flatnonzero(missing):
        before = index[n - 1] if n > 0 else 0
        inside = (np.linalg.norm(positions[n] - mission.waypoints[before])
                  <= mission.detection_radius)
        index[n] = before + 1 if inside and before < last else before
    return index


def _tick_values(bag: BagArrays, topic: str, grid: np.ndarray, width: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """
    Values of ``topic`` at the tick stamps ``grid``, NaN where it has none.

    The mask of those missing ticks.
    """
    arrays = bag.by_topic[topic]
    values = np.full((len(grid), width), np.nan)
    if arrays.t_ns.size == 0:
        return values, np.ones(len(grid), dtype=bool)
    where = np.minimum(np.searchsorted(arrays.t_ns, grid), arrays.t_ns.size - 1)
    found = arrays.t_ns[where] == grid
    values[found] = arrays.values[where[found]]
    return values, ~found


def _missing_line(topic: str, missing: np.ndarray, grid: np.ndarray, consequence: str) -> str:
    first = grid[np.flatnonzero(missing)[0]] / 1e9
    return (f'{topic}: {int(missing.sum())} of {len(grid)} ticks have no message (the first '
            f'at {first:.2f} s); {consequence}')


def _states(bag: BagArrays, bag_dir: str | Path, problems: list[str]
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Stamps (ns), [r_G, q] rows and world velocities of every recorded state.

    From ``/quad/odometry`` (every attitude step; its twist is in ``base_link`` and is
    rotated into ``world``), or, in a bag without it, from the pairs of ``/quad/pose`` and
    ``/quad/twist``.
    """
    odometry = bag.by_topic[topics.ODOMETRY]
    if odometry.t_ns.size:
        rows = odometry.values
        return odometry.t_ns, rows[:, :7], rotate(rows[:, 3:7], rows[:, 7:])
    pose, twist = bag.by_topic[topics.POSE], bag.by_topic[topics.TWIST]
    state_t = np.intersect1d(pose.t_ns, twist.t_ns)
    if state_t.size == 0:
        raise RecordError(f'{bag_dir}: no state ({topics.ODOMETRY}, or {topics.POSE} with '
                          f'{topics.TWIST}) in the bag')
    for name, arrays in ((topics.POSE, pose), (topics.TWIST, twist)):
        if arrays.t_ns.size > state_t.size:
            problems.append(f'{arrays.t_ns.size - state_t.size} {name} messages without '
                            f'their pair were left out')
    return (state_t, pose.values[np.searchsorted(pose.t_ns, state_t)],
            twist.values[np.searchsorted(twist.t_ns, state_t)])


def from_bag(bag_dir: str | Path, config_path: str | Path) -> FlightRecord:
    """
    Return the record of a node-graph bag (rosbag2 MCAP directory) flown with ``config_path``.

    The ticks are the states whose stamps are multiples of T. s_bar is not on the bag: it is
    recomputed with eq. 21 from s at each phase start (the first tick and each tick where the
    active waypoint changes), which is what the guidance did unless its parameters were
    changed in flight (a fresh phase the bag does not show). The applied u comes from the
    setpoints: F = |F_bar| R(q_sp) e_z, u = F/m + g_G. A tick without its /waypoints/active
    message gets the waypoint manager's rule on its state; one without s_k uses
    s = (r - w_j) + v (eq. 12) for s_0; ticks without all of s_k, u_k and the setpoints are
    left out. A truncated bag gives the readable part. ``problems`` says what was lost.
    """
    mission = Mission.from_file(config_path)
    bag = read_bag_arrays(bag_dir)
    problems = list(bag.problems)
    state_t, pose_rows, velocity = _states(bag, bag_dir, problems)
    period = mission.sampling_period_ns
    grid = state_t[state_t % period == 0]
    if grid.size == 0 or grid[0] != 0:
        raise RecordError(f'{bag_dir}: no state at t = 0 (the first tick): is T = '
                          f'{mission.sampling_time:g} s the one this flight flew?')
    grid_state = np.searchsorted(state_t, grid)
    points, no_active = _tick_values(bag, topics.ACTIVE_WAYPOINT, grid, 3)
    active = _active_indices(points, grid, mission.waypoints)
    if no_active.any():
        active = _infer_missing_active(active, no_active, pose_rows[grid_state, :3], mission)
        problems.append(_missing_line(topics.ACTIVE_WAYPOINT, no_active, grid,
                                      'their active waypoint was inferred from the states '
                                      'with eq. 19'))
    s, no_s = _tick_values(bag, topics.SLIDING_SURFACE, grid, 3)
    s_filled = np.where(no_s[:, None], pose_rows[grid_state, :3] - mission.waypoints[active]
                        + velocity[grid_state], s)
    k = grid // period
    s_bar = reaching_reference(k, active, s_filled, mission.convergence_steps)
    keep = ~no_s
    for name, width in ((topics.CONTROL_INPUT, 3), (topics.THRUST_SETPOINT, 3),
                        (topics.ATTITUDE_SETPOINT, 4)):
        keep &= ~_tick_values(bag, name, grid, width)[1]
    if not keep.any():
        raise RecordError(f'{bag_dir}: no guidance tick with s_k, u_k and the setpoints')
    if not keep.all():
        problems.append(f'{int((~keep).sum())} of {len(grid)} ticks lack s_k, u_k or a '
                        f'setpoint and were left out (the first at '
                        f'{grid[np.flatnonzero(~keep)[0]] / 1e9:.2f} s)')
    tick_t = grid[keep]
    u = _tick_values(bag, topics.CONTROL_INPUT, tick_t, 3)[0]
    thrust = _tick_values(bag, topics.THRUST_SETPOINT, tick_t, 3)[0][:, 2]
    attitude = _tick_values(bag, topics.ATTITUDE_SETPOINT, tick_t, 4)[0]
    wind = bag.by_topic[topics.WIND]
    tick_state = np.searchsorted(state_t, tick_t)
    truth = bag.by_topic[topics.GROUND_TRUTH]
    if truth.t_ns.size:
        rows = _tick_values(bag, topics.GROUND_TRUTH, tick_t, 10)[0]
        true_position, true_velocity = rows[:, :3], rotate(rows[:, 3:7], rows[:, 7:])
    else:   # another plant's bag: its states are the best truth there is
        true_position, true_velocity = pose_rows[tick_state, :3], velocity[tick_state]
    measured_position, no_pose = _tick_values(bag, topics.POSE, tick_t, 7)
    measured_velocity, no_twist = _tick_values(bag, topics.TWIST, tick_t, 3)
    measured_position, measured_velocity = measured_position[:, :3], measured_velocity.copy()
    # the guidance read them where the bag lost them: the tick's state instead
    for topic, values, lost, state_values in ((topics.POSE, measured_position, no_pose,
                                               pose_rows[:, :3]),
                                              (topics.TWIST, measured_velocity, no_twist,
                                               velocity)):
        if lost.any():
            values[lost] = state_values[tick_state[lost]]
            problems.append(_missing_line(topic, lost, tick_t, 'what the guidance read '
                                          'there is taken as the state of the tick'))
    return FlightRecord(
        mission=mission, state_t_ns=state_t, position=pose_rows[:, :3],
        velocity=velocity, quaternion=pose_rows[:, 3:], tick_t_ns=tick_t, tick_k=k[keep],
        active_index=active[keep], active_waypoint=mission.waypoints[active[keep]],
        sliding_surface=s[keep], reaching_reference=s_bar[keep], control_input=u,
        applied_control_input=applied_from_setpoints(thrust, attitude, mission.mass,
                                                     mission.gravity),
        thrust=thrust, attitude_setpoint=attitude,
        measured_position=measured_position, measured_velocity=measured_velocity,
        true_position=true_position, true_velocity=true_velocity, wind_t_ns=wind.t_ns,
        wind_force=wind.values, status_known=bag.status_known,
        status_complete_ns=bag.complete_ns, source=str(bag_dir), problems=tuple(problems))


HISTORY_ARRAYS = ('step_time_ns', 'step_position', 'step_velocity', 'step_quaternion',
                  'step_wind_force', 'tick_time_ns', 'tick_k', 'tick_active_index',
                  'tick_active_waypoint', 'tick_sliding_surface', 'tick_reaching_reference',
                  'tick_control_input', 'tick_applied_control_input', 'tick_thrust',
                  'tick_attitude_setpoint')
MEASURED_ARRAYS = ('tick_measured_position', 'tick_measured_velocity')
"""What the guidance read, in histories since the measurement model (issue 27)."""


def _history_status(npz_path: Path) -> tuple[bool, int | None]:
    """Return the offline runner's own completion, from the summary.json beside the history."""
    summary_path = npz_path.with_name('summary.json')
    try:
        summary = json.loads(summary_path.read_text())
    except (OSError, ValueError):
        return False, None
    if not isinstance(summary, dict) or 'completed' not in summary:
        return False, None
    time_s = summary.get('mission_time_s')
    if not summary['completed'] or time_s is None:
        return True, None
    return True, int(round(float(time_s) * 1e9))


def from_history(npz_path: str | Path, config_path: str | Path) -> FlightRecord:
    """
    Return the record of an offline runner's ``history.npz`` flown with ``config_path``.

    The wind samples are the attitude steps at multiples of the wind period (the draws). The
    mission status is the ``summary.json`` beside the history when there is one.
    """
    mission = Mission.from_file(config_path)
    npz_path = Path(npz_path)
    try:
        with np.load(npz_path) as data:
            missing = [name for name in HISTORY_ARRAYS if name not in data.files]
            if missing:
                raise RecordError(f'{npz_path}: not an offline runner history '
                                  f"(missing {', '.join(missing)})")
            h = {name: np.array(data[name]) for name in HISTORY_ARRAYS + MEASURED_ARRAYS
                 if name in data.files}
    except (OSError, ValueError) as err:
        if isinstance(err, RecordError):
            raise
        raise RecordError(f'{npz_path}: cannot read it as a .npz history '
                          f"({getattr(err, 'strerror', None) or err})") from None
    active = h['tick_active_index'].astype(int)
    if active.size == 0 or active.max() >= len(mission.waypoints) or not np.array_equal(
            h['tick_active_waypoint'], mission.waypoints[active]):
        raise RecordError(f'{npz_path}: its active waypoints are not the config\'s mission '
                          f'{mission.waypoints.tolist()}: does the config belong to this flight?')
    draws = h['step_time_ns'] % mission.wind_period_ns == 0
    status_known, complete_ns = _history_status(npz_path)
    ticks = np.searchsorted(h['step_time_ns'], h['tick_time_ns'])
    truth = h['step_position'][ticks], h['step_velocity'][ticks]
    # a history from before the measurement model: the guidance read the truth
    measured = tuple(h.get(name, value) for name, value in zip(MEASURED_ARRAYS, truth))
    return FlightRecord(
        mission=mission, state_t_ns=h['step_time_ns'].astype(np.int64),
        position=h['step_position'], velocity=h['step_velocity'],
        quaternion=h['step_quaternion'], tick_t_ns=h['tick_time_ns'].astype(np.int64),
        tick_k=h['tick_k'].astype(np.int64), active_index=active,
        active_waypoint=h['tick_active_waypoint'], sliding_surface=h['tick_sliding_surface'],
        reaching_reference=h['tick_reaching_reference'],
        control_input=h['tick_control_input'],
        applied_control_input=h['tick_applied_control_input'], thrust=h['tick_thrust'],
        attitude_setpoint=h['tick_attitude_setpoint'], measured_position=measured[0],
        measured_velocity=measured[1], true_position=truth[0], true_velocity=truth[1],
        wind_t_ns=h['step_time_ns'][draws].astype(np.int64),
        wind_force=h['step_wind_force'][draws], status_known=status_known,
        status_complete_ns=complete_ns, source=str(npz_path))
