"""The distribution of a per-mission metric: median, p95, worst and mean (no plotting)."""

from __future__ import annotations

import numpy as np

SMALLER_IS_WORSE = ('band_fraction', 'thrust_min_n')


def smaller_is_worse(name: str) -> bool:
    """Whether a smaller value of the metric ``name`` is the worse one."""
    return name.startswith(SMALLER_IS_WORSE)


def distribution(values: np.ndarray, name: str) -> dict[str, float | int | None]:
    """n, median, p95 (95 % of missions no worse), worst and mean of the defined values."""
    v = values[np.isfinite(values)]
    if v.size == 0:
        return {'n': 0, 'median': None, 'p95': None, 'worst': None, 'mean': None}
    low = smaller_is_worse(name)
    return {'n': int(v.size), 'median': float(np.median(v)),
            'p95': float(np.percentile(v, 5.0 if low else 95.0)),
            'worst': float(v.min() if low else v.max()), 'mean': float(v.mean())}
