"""The study runner's local Dask cluster: its workers profile only when asked."""

from __future__ import annotations

from pathlib import Path
import subprocess
import time

from ament_index_python.packages import get_package_prefix
from mission_runner.study import dask_client
import pytest

BUSY_S = 1.5    # s of Python work: longer than the profiler's 1 s cycle (a worker reports
#                only after its first cycle), sampled every 10 ms when the profiler is on


def busy(seconds: float) -> int:
    """Spin in Python for ``seconds`` (the profiler sees this frame) and return the loops."""
    loops, end = 0, time.perf_counter() + seconds
    while time.perf_counter() < end:
        loops += 1
    return loops


@pytest.mark.parametrize('profile', [False, True])
def test_the_local_workers_profile_only_when_asked(profile):
    with dask_client(None, 1, profile) as client:
        assert client.submit(busy, BUSY_S, pure=False).result() > 0
        samples = client.profile()['count']
    if profile:
        assert samples > 0    # ~150 at 10 ms; any sample shows the profiler ran
    else:
        assert samples == 0


def test_dask_profile_with_a_scheduler_is_one_line_exit_2(tmp_path):
    study = Path(get_package_prefix('mission_runner')) / 'lib' / 'mission_runner' / 'study'
    result = subprocess.run([str(study), str(tmp_path / 'any.yaml'), '--scheduler',
                             'tcp://127.0.0.1:1', '--dask-profile'], capture_output=True,
                            text=True, cwd=tmp_path, timeout=120)
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        'study: error: --dask-profile: sets the local cluster; with --scheduler the workers '
        'keep their own setting (distributed.worker.profile.enabled)']
    assert list(tmp_path.iterdir()) == []
