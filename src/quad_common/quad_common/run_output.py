"""Where a tool writes its results, and the machine its figures came from."""

from __future__ import annotations

from datetime import datetime
import os
from pathlib import Path
import platform

import numpy as np
from quad_common.params import ConfigError


def writable_output_dir(path: Path, option: str = '--out') -> Path:
    """Create ``path`` if needed and prove it writable; ConfigError (one line) if not."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / '.write_test'
        probe.write_bytes(b'')
        probe.unlink()
    except OSError as err:
        raise ConfigError(f'{option} {path}: cannot write there ({err.strerror or err})') from None
    return path


def run_output_dir(out: Path | None, kind: str, suffix: str) -> Path:
    """
    ``out``, or ``runs/<kind>_<local date-time>_<suffix>``, created and proven writable.

    (:func:`writable_output_dir`: ConfigError, one line, if not).
    """
    stamp = datetime.now().strftime('%Y%m%d-%H%M%S')
    return writable_output_dir(out or Path('runs') / f'{kind}_{stamp}_{suffix}')


def describe_machine() -> str:
    """CPU model, cores, OS, Python and numpy versions: quote figures with it."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return (f'{model}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, '
            f'Python {platform.python_version()}, numpy {np.__version__}')
