"""The ``analyze`` command on synthetic bags: what it writes, and one-line refusals."""

from __future__ import annotations

import json
import shutil

from mission_analysis.analyze import main
from mission_analysis.figures import FIGURES
import pytest
from synthetic_flights import PAPER_MISSION
from test_flight_record import paper_flight, write_bag

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


@pytest.fixture(scope='module')
def run_folder(tmp_path_factory):
    """Return a run folder as run_mission.sh leaves it: bag/ and config.yaml."""
    folder = tmp_path_factory.mktemp('run')
    write_bag(paper_flight(), folder / 'bag')
    shutil.copy(PAPER_MISSION, folder / 'config.yaml')
    return folder


def test_writes_figures_metrics_and_report_into_the_run_folder(run_folder, capsys):
    assert main([str(run_folder / 'bag')]) == 0
    out = capsys.readouterr().out
    assert f"wrote {run_folder / 'metrics.json'}" in out
    for name in FIGURES:
        assert (run_folder / name).read_bytes()[:8] == PNG_MAGIC, name
    metrics = json.loads((run_folder / 'metrics.json').read_text())
    assert metrics['completed'] and len(metrics['waypoints']) == 5
    report = (run_folder / 'report.md').read_text()
    for name in FIGURES:
        assert f']({name})' in report
    assert '## Condition (22) per segment' in report


def one_line_error(capsys) -> str:
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert len(lines) == 1, captured.err
    assert 'Traceback' not in captured.err
    return lines[0]


@pytest.mark.parametrize('args, message', [
    ([], 'give either a BAG or --history NPZ'),
    (['{tmp}/nothing'], '{tmp}/nothing: no such file or directory'),
    (['{run}/bag', '--history', '{run}/h.npz'], 'give either a BAG or --history NPZ'),
    (['{run}/bag', '--config', '{tmp}/none.yaml'], 'no config: {tmp}/none.yaml does not exist'),
    (['{run}/bag', '--bogus'], 'unrecognized arguments: --bogus'),
    (['{tmp}', '--config', '{run}/config.yaml'], '{tmp}: not a bag'),
    (['--history', '{run}/config.yaml', '--config', '{run}/config.yaml'],
     'cannot read it as a .npz history'),
])
def test_bad_input_is_one_line_and_exit_2(run_folder, tmp_path, capsys, args, message):
    fill = {'run': run_folder, 'tmp': tmp_path}
    assert main([a.format(**fill) for a in args]) == 2
    line = one_line_error(capsys)
    assert line.startswith('analyze: error: ') and message.format(**fill) in line, line


def test_bag_without_its_config_is_refused(run_folder, tmp_path, capsys):
    shutil.copytree(run_folder / 'bag', tmp_path / 'bag')
    assert main([str(tmp_path / 'bag')]) == 2
    assert one_line_error(capsys) == (f"analyze: error: no config: {tmp_path / 'config.yaml'} "
                                      f"does not exist (give the mission parameter file with "
                                      f"--config FILE)")


def test_a_config_that_does_not_validate_is_one_line(run_folder, tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text((run_folder / 'config.yaml').read_text().replace(
        'convergence_steps: [60, 60, 60]', 'convergence_steps: [60, 0, 60]'))
    assert main([str(run_folder / 'bag'), '--config', str(bad), '--out', str(tmp_path)]) == 2
    assert 'convergence_steps' in one_line_error(capsys)


def test_truncated_bag_is_analysed_with_a_warning(tmp_path, capsys):
    write_bag(paper_flight(), tmp_path / 'bag', close=False)
    shutil.copy(PAPER_MISSION, tmp_path / 'config.yaml')
    assert main([str(tmp_path / 'bag')]) == 0
    captured = capsys.readouterr()
    warnings = [line for line in captured.err.splitlines() if line.startswith('analyze: warning')]
    assert any('lost' in line for line in warnings), captured.err
    metrics = json.loads((tmp_path / 'metrics.json').read_text())
    assert metrics['problems'] and not metrics['completed']
    assert '## What could not be read' in (tmp_path / 'report.md').read_text()
