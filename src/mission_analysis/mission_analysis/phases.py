"""
Reaching phases of a flight, rebuilt from its ticks (Section 3.3, eq. 21). numpy only.

A reaching phase starts on the first tick and on every tick at which the active waypoint
changes (the waypoint manager switches on the tick where it detects w_j, eq. 19, and the
guidance starts the new phase on that same tick): k_{j-1} = that tick, s_0 = s_k there,
relative to the newly active waypoint. Within a phase, s_bar follows eq. 21.
"""

from __future__ import annotations

import numpy as np


def phase_starts(active_index: np.ndarray) -> np.ndarray:
    """
    Tick indices (into the tick arrays) at which a reaching phase starts.

    0 and each change of the active waypoint index.
    """
    active = np.asarray(active_index)
    if active.size == 0:
        return np.zeros(0, dtype=int)
    changes = np.flatnonzero(active[1:] != active[:-1]) + 1
    return np.concatenate([[0], changes]).astype(int)


def phase_of_ticks(active_index: np.ndarray) -> np.ndarray:
    """For every tick, the number (0-based) of the reaching phase it belongs to."""
    active = np.asarray(active_index)
    if active.size == 0:
        return np.zeros(0, dtype=int)
    return np.concatenate([[0], np.cumsum(active[1:] != active[:-1])]).astype(int)


def reaching_reference(k: np.ndarray, active_index: np.ndarray, sliding_surface: np.ndarray,
                       convergence_steps: np.ndarray) -> np.ndarray:
    """
    s_bar_k of eq. 21 at every tick (m), with s_0 = s at each phase's first tick.

    ``k`` (n,) ticks, ``active_index`` (n,), ``sliding_surface`` (n, 3) s_k (m),
    ``convergence_steps`` tau (3,) in samples of T. Evaluated with the guidance's own float
    operations (``(tau + k_start - k) / tau * s_0`` where positive, else 0), so it reproduces
    what the guidance computed bit for bit.
    """
    k = np.asarray(k, dtype=np.int64)
    s = np.asarray(sliding_surface, dtype=float).reshape(-1, 3)
    tau = np.asarray(convergence_steps, dtype=float)
    if k.size == 0:
        return np.zeros((0, 3))
    starts = phase_starts(active_index)
    phase = phase_of_ticks(active_index)
    k_start = k[starts][phase]
    s_0 = s[starts][phase]
    remaining = tau[None, :] + k_start[:, None] - k[:, None]
    return np.where(remaining > 0.0, remaining / tau[None, :] * s_0, 0.0)
