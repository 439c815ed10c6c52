"""
The study runner on real Dask processes: a scheduler and two workers, kills, resumes.

Each test starts what it needs as separate processes (``dask scheduler``, ``dask worker``,
the installed ``study``) on 127.0.0.1 with ports of its own, and stops them; the conftest's
marks fail a test that leaves one running. A short mission (climb to 1 m, 0.5 m sideways,
about 5 s of sim time) keeps a chunk at seconds. The reference is one uninterrupted local
run; every other way of running the study must give the same table, row for row.
"""

from __future__ import annotations

import json
from pathlib import Path
import shutil
import signal
import socket
import sys
import time

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from support.processes import descendants, LoggedProcess, logs

PAPER_WAYPOINTS = ('waypoints: [0.0, 0.0, 3.0,  3.0, 0.0, 3.0,  3.0, 3.0, 3.0,  '
                   '6.0, 3.0, 3.0,  6.0, 3.0, 0.0]')
# The numpy kernel (the reference path, the same flights): a one-mission chunk then takes
# seconds, so a study of 12 chunks is still flying when the tests below kill a worker or
# interrupt it after its first chunk; with the compiled kernel the whole study ends within
# about a second of that chunk, before the signal (both failed so in a fresh-clone run).
STUDY = """config: short.yaml
seeds: {start: 2, count: 6}
kernel: numpy
axes:
  smc_guidance_node.convergence_steps: [[10, 10, 10], [15, 15, 15]]
  wind_scale: [1.0, 2.0]
zip: [[smc_guidance_node.convergence_steps, wind_scale]]
"""
MISSIONS = 12           # 2 zipped cells x 6 seeds
RUN_TIMEOUT_S = 900     # a whole study on a loaded 2-core machine (a chunk is ~10 s there)
START_TIMEOUT_S = 120   # a Dask process up and listening on a loaded machine


@pytest.fixture(scope='module')
def study_dir(repo_root, tmp_path_factory) -> Path:
    """Return a folder with the short mission's config and the study file naming it."""
    folder = tmp_path_factory.mktemp('study')
    text = (repo_root / 'config' / 'paper_mission.yaml').read_text()
    assert PAPER_WAYPOINTS in text
    (folder / 'short.yaml').write_text(
        text.replace(PAPER_WAYPOINTS, 'waypoints: [0.0, 0.0, 1.0,  0.5, 0.0, 1.0]'))
    (folder / 'study.yaml').write_text(STUDY)
    return folder


def study_command(ros_executable, study_dir: Path, out: Path, *args: str) -> list[str]:
    return [str(ros_executable('mission_runner', 'study')), str(study_dir / 'study.yaml'),
            '--out', str(out), *args]


def run_study(ros_executable, env, study_dir: Path, out: Path, *args: str) -> LoggedProcess:
    """Return the study run to its end; fails the test (with its output) unless it exits 0."""
    proc = LoggedProcess('study', study_command(ros_executable, study_dir, out, *args), env)
    status = proc.wait(RUN_TIMEOUT_S)
    if status is None:
        proc.kill()
    assert status == 0, logs(proc)
    return proc


@pytest.fixture(scope='module')
def reference(ros_executable, new_ros_env, study_dir, tmp_path_factory) -> Path:
    """Return the uninterrupted local run (default workers and chunks): its study.parquet."""
    out = tmp_path_factory.mktemp('reference') / 'out'
    run_study(ros_executable, new_ros_env(), study_dir, out)
    return out / 'study.parquet'


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        return sock.getsockname()[1]


def wait_for_port(port: int, proc: LoggedProcess) -> None:
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        assert proc.proc.poll() is None, logs(proc)
        with socket.socket() as sock:
            sock.settimeout(1.0)
            if sock.connect_ex(('127.0.0.1', port)) == 0:
                return
        time.sleep(0.2)
    pytest.fail(f'{proc.name} does not listen on 127.0.0.1:{port}\n{logs(proc)}')


def dask_cli() -> str:
    return shutil.which('dask') or str(Path(sys.executable).parent / 'dask')


@pytest.fixture
def cluster(ros_env):
    """
    ``dask scheduler`` and two ``dask worker`` processes (no nanny, one thread each) on 127.0.0.1.

    Yields (address, workers) once both workers have registered.
    """
    from distributed import Client
    port, dashboard = free_port(), free_port()
    address = f'tcp://127.0.0.1:{port}'
    scheduler = LoggedProcess('dask scheduler', [
        dask_cli(), 'scheduler', '--host', '127.0.0.1', '--port', str(port),
        '--dashboard-address', f'127.0.0.1:{dashboard}'], ros_env)
    started = [scheduler]
    try:
        wait_for_port(port, scheduler)
        for i in range(2):
            started.append(LoggedProcess(f'dask worker {i}', [
                dask_cli(), 'worker', address, '--host', '127.0.0.1', '--no-nanny',
                '--nthreads', '1', '--no-dashboard', '--name', f'w{i}'], ros_env))
        with Client(address, timeout='60s') as client:
            client.wait_for_workers(2, timeout=START_TIMEOUT_S)
        yield address, started[1:]
    finally:
        for proc in reversed(started):
            if proc.interrupt(30, signal.SIGTERM) is None:
                proc.kill()


def assert_equal_tables(path: Path, reference: Path) -> None:
    table, expected = pq.read_table(path), pq.read_table(reference)
    assert table.num_rows == MISSIONS
    assert table.column_names == expected.column_names
    assert table.schema.equals(expected.schema)
    for name in expected.column_names:   # NaN (a metric not defined) equals NaN
        column, want = table.column(name), expected.column(name)
        if pa.types.is_floating(want.type):
            assert np.array_equal(column.to_numpy(), want.to_numpy(), equal_nan=True), name
        else:
            assert column.to_pylist() == want.to_pylist(), name


def wait_for_chunks(out: Path, proc: LoggedProcess, count: int) -> None:
    """Wait until ``count`` chunk files are on disk (the study is flying)."""
    deadline = time.monotonic() + RUN_TIMEOUT_S
    while len(list((out / 'chunks').glob('*.parquet'))) < count:
        assert proc.proc.poll() is None, logs(proc)
        assert time.monotonic() < deadline, logs(proc)
        time.sleep(0.2)


def test_a_dask_cluster_gives_the_local_table(ros_executable, ros_env, study_dir, reference,
                                              cluster, tmp_path):
    address, _ = cluster
    out = tmp_path / 'out'
    proc = run_study(ros_executable, ros_env, study_dir, out, '--scheduler', address,
                     '--chunk-size', '2')
    assert address in proc.log
    assert_equal_tables(out / 'study.parquet', reference)
    # The cluster's workers keep their own profiler setting: the record does not claim one.
    assert json.loads((out / 'study.json').read_text())['dask_profile'] is None


def test_a_worker_killed_while_tasks_run(ros_executable, ros_env, study_dir, reference,
                                         cluster, tmp_path):
    address, workers = cluster
    out = tmp_path / 'out'
    proc = LoggedProcess('study', study_command(ros_executable, study_dir, out, '--scheduler',
                                                address, '--chunk-size', '1'), ros_env)
    try:
        wait_for_chunks(out, proc, 1)
        workers[0].proc.send_signal(signal.SIGKILL)
        assert workers[0].wait(30) == -signal.SIGKILL
        assert len(list((out / 'chunks').glob('*.parquet'))) < MISSIONS, 'killed too late'
        assert proc.wait(RUN_TIMEOUT_S) == 0, logs(proc, *workers)
    finally:
        proc.kill()
    assert_equal_tables(out / 'study.parquet', reference)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM, signal.SIGKILL],
                         ids=['ctrl-c', 'sigterm', 'sigkill'])
def test_an_interrupted_study_resumes_to_the_same_table(ros_executable, ros_env, study_dir,
                                                        reference, tmp_path, sig):
    out = tmp_path / 'out'
    proc = LoggedProcess('study', study_command(ros_executable, study_dir, out, '--workers',
                                                '2', '--chunk-size', '1'), ros_env)
    try:
        wait_for_chunks(out, proc, 1)
        children = descendants(proc.proc.pid)
        status = proc.interrupt(120, sig)
        assert status == (-signal.SIGKILL if sig == signal.SIGKILL else 130), logs(proc)
        deadline = time.monotonic() + 60   # the local workers notice their parent is gone
        while any(Path(f'/proc/{pid}').exists() for pid in children):
            assert time.monotonic() < deadline, f'workers {children} outlived the study'
            time.sleep(0.2)
    finally:
        proc.kill()
    done = len(list((out / 'chunks').glob('*.parquet')))
    assert 0 < done < MISSIONS, f'{done} chunks: interrupted too late to prove the resume'
    resumed = run_study(ros_executable, ros_env, study_dir, out, '--resume')
    assert f'({done} done)' in resumed.log
    assert f'{MISSIONS - done} flown now' in resumed.log
    assert_equal_tables(out / 'study.parquet', reference)


def test_resume_refuses_another_study(ros_executable, ros_env, study_dir, reference, tmp_path):
    other = tmp_path / 'study.yaml'
    other.write_text(STUDY.replace('count: 6', 'count: 7').replace(
        'config: short.yaml', f"config: {study_dir / 'short.yaml'}"))
    out = reference.parent
    before = sorted(p.name for p in out.rglob('*'))
    proc = LoggedProcess('study', [str(ros_executable('mission_runner', 'study')), str(other),
                                   '--out', str(out), '--resume'], ros_env)
    assert proc.wait(120) == 2, logs(proc)
    assert len(proc.lines) == 1 and 'holds another study' in proc.lines[0], logs(proc)
    assert sorted(p.name for p in out.rglob('*')) == before


def test_resume_refuses_a_study_flown_with_other_metrics(ros_executable, ros_env, study_dir,
                                                         reference, tmp_path):
    out = tmp_path / 'older'
    shutil.copytree(reference.parent, out)
    record = out / 'study_input.json'
    held = json.loads(record.read_text())
    held['metrics'].remove('band_fraction_true')   # as a runner before issue 27 wrote it
    record.write_text(json.dumps(held))
    before = sorted(p.name for p in out.rglob('*'))
    proc = LoggedProcess('study', [str(ros_executable('mission_runner', 'study')),
                                   str(study_dir / 'study.yaml'), '--out', str(out), '--resume'],
                         ros_env)
    assert proc.wait(120) == 2, logs(proc)
    assert len(proc.lines) == 1, logs(proc)
    assert 'with other metrics (this one adds: band_fraction_true)' in proc.lines[0], logs(proc)
    assert sorted(p.name for p in out.rglob('*')) == before


def test_the_table_reads_back_with_pandas_and_duckdb(reference):
    import duckdb
    import pandas
    expected = pq.read_table(reference)
    frame = pandas.read_parquet(reference)
    assert list(frame.columns) == expected.column_names and len(frame) == MISSIONS
    assert frame['seed'].tolist() == expected.column('seed').to_pylist()
    rows = duckdb.sql(
        f"SELECT cell, seed, mission_time_s, band_fraction_z, "
        f"\"smc_guidance_node.convergence_steps\" FROM read_parquet('{reference}') "
        f"ORDER BY cell, seed").fetchall()
    assert [r[0] for r in rows] == expected.column('cell').to_pylist()
    assert [r[2] for r in rows] == expected.column('mission_time_s').to_pylist()
    assert [r[4] for r in rows] == expected.column(
        'smc_guidance_node.convergence_steps').to_pylist()
    grouped = duckdb.sql(f"SELECT wind_scale, avg(completed::INT) FROM "
                         f"read_parquet('{reference}') GROUP BY wind_scale "
                         f"ORDER BY wind_scale").fetchall()
    assert [g[0] for g in grouped] == [1.0, 2.0]


def test_study_json_counts_the_tasks_time_within_the_workers_time(reference):
    run = json.loads((reference.parent / 'study.json').read_text())
    assert run['missions_flown'] == MISSIONS and run['dask_profile'] is False
    # Each task's time is measured on its worker inside the run: positive, and no more than
    # the workers had between the cluster's start and stop.
    assert 0.0 < run['task_time_s'] <= run['wall_time_s'] * run['workers']
