"""The study file and the config checks before anything flies: cells, bad input, typos."""

from __future__ import annotations

from pathlib import Path
import subprocess

from ament_index_python.packages import get_package_prefix
from mission_runner.study_file import load_study, StudyError
from mission_runner.study_runner import fly_chunk, missing_chunks
import numpy as np
import pytest

CONFIG_DIR = Path(__file__).resolve().parents[3] / 'config'
PAPER_MISSION = CONFIG_DIR / 'paper_mission.yaml'
PAPER_WAYPOINTS = ('waypoints: [0.0, 0.0, 3.0,  3.0, 0.0, 3.0,  3.0, 3.0, 3.0,  '
                   '6.0, 3.0, 3.0,  6.0, 3.0, 0.0]')


def executable(name: str) -> Path:
    return Path(get_package_prefix('mission_runner')) / 'lib' / 'mission_runner' / name


def run(name: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(executable(name)), *args], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


def write_study(folder: Path, axes: str, seeds: str = '{start: 0, count: 4}',
                extra: str = '') -> Path:
    path = folder / 'study.yaml'
    path.write_text(f'config: {PAPER_MISSION}\nseeds: {seeds}\n{extra}axes:\n{axes}')
    return path


def test_axes_form_a_grid_and_zipped_axes_move_together(tmp_path):
    path = write_study(tmp_path, '  smc_guidance_node.convergence_steps: [[20, 20, 20], '
                       '[40, 40, 40]]\n  wind_scale: [0.5, 1.0]\n  quad_sim_node.mass: [0.9, '
                       '1.1]\n', extra='zip: [[wind_scale, quad_sim_node.mass]]\n')
    plan = load_study(path)
    assert [list(c.values.values()) for c in plan.cells] == [
        [[20, 20, 20], 0.5, 0.9], [[20, 20, 20], 1.0, 1.1],
        [[40, 40, 40], 0.5, 0.9], [[40, 40, 40], 1.0, 1.1]]
    mission = plan.cells[3].study.mission()
    np.testing.assert_array_equal(mission.guidance.convergence_steps, [40, 40, 40])
    assert mission.plant.mass == 1.1 and mission.guidance.mass == 1.0  # the guidance keeps m
    assert mission.plant.wind_force_max == pytest.approx((0.2, 0.2, 0.15))  # x1.0
    assert plan.cells[0].study.mission().plant.wind_force_max == pytest.approx(
        (0.1, 0.1, 0.075))
    assert len({c.key for c in plan.cells}) == 4


def test_a_shared_axis_governs_every_node(tmp_path):
    path = write_study(tmp_path, '  attitude_rate: [250.0, 1000.0]\n')
    plan = load_study(path)
    assert [1e9 / c.study.mission().plant.attitude_step_ns for c in plan.cells] == [250, 1000]
    assert [c.study.mission().attitude.attitude_rate for c in plan.cells] == [250, 1000]


BAD_STUDIES = [
    ('  smc_guidance_node.convergence_step: [[1, 1, 1]]\n', '',
     'axis smc_guidance_node.convergence_step: unknown parameter (did you mean '
     "'convergence_steps'?)"),
    ('  smc_guidance_node.convergence_steps: [[60, 60, 60], [0, 60, 60]]\n', '',
     'axis smc_guidance_node.convergence_steps = [0, 60, 60]: smc_guidance_node.'
     'convergence_steps: expected a list of 3 finite integers each >= 1'),
    ('  quad_sim_node.mass: [1.0, -0.5]\n', '',
     'axis quad_sim_node.mass = -0.5: quad_sim_node.mass: expected a finite number > 0'),
    ('  wind_scale: []\n', '', 'axis wind_scale: expected a non-empty list of values'),
    ('  wind_scale: [1.0, 0.0]\n', '', 'axis wind_scale: value 0.0: expected a positive number'),
    ('  wind_model: [gaussian, storm]\n', '', "axis wind_model: value 'storm': expected one of"),
    ('  controller: [smc, mpc]\n', '', "axis controller: value 'mpc': expected one of smc, pid"),
    ('  quad_sim_nod.mass: [1.0]\n', '', "axis quad_sim_nod.mass: unknown node 'quad_sim_nod'"),
    ('  attitude_rate: [333.0]\n', '', 'axis attitude_rate = 333.0: '),
    ('  wind_scale: [1.0]\n', '{start: -1, count: 4}', 'seeds.start: expected an integer >= 0'),
    ('  wind_scale: [1.0]\n', '{start: 0, count: 0}', 'seeds.count: expected an integer >= 1'),
    ('  wind_scale: [1.0, 2.0]\n  quad_sim_node.mass: [1.0]\n', 'zip',
     'zip: axes wind_scale, quad_sim_node.mass have different numbers of values (2, 1)'),
]


@pytest.mark.parametrize('axes, seeds, message', BAD_STUDIES)
def test_a_bad_study_is_one_line_exit_2_and_nothing_written(axes, seeds, message, tmp_path):
    extra = 'zip: [[wind_scale, quad_sim_node.mass]]\n' if seeds == 'zip' else ''
    seeds = '{start: 0, count: 4}' if seeds in ('', 'zip') else seeds
    path = write_study(tmp_path, axes, seeds, extra)
    with pytest.raises(StudyError) as err:
        load_study(path)
    assert message in str(err.value)
    result = run('study', str(path), '--out', str(tmp_path / 'out'), cwd=tmp_path)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('study: error:') and message in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ['study.yaml']  # nothing written


@pytest.fixture
def typo_config(tmp_path) -> Path:
    """Return the paper config with ``detection_radus: 0.3``, a typo of ``detection_radius``."""
    text = PAPER_MISSION.read_text()
    assert 'detection_radius: 0.5' in text
    path = tmp_path / 'typo.yaml'
    path.write_text(text.replace('detection_radius: 0.5', 'detection_radus: 0.3'))
    return path


TYPO = 'waypoint_manager_node.detection_radus: unknown parameter (did you mean ' \
       "'detection_radius'?)"


@pytest.mark.parametrize('tool', ['offline_runner', 'monte_carlo', 'study'])
def test_an_unknown_config_key_is_refused_naming_the_nearest(tool, typo_config, tmp_path):
    args = {'offline_runner': ['--config', str(typo_config), '--check'],
            'monte_carlo': ['--runs', '2', '--config', str(typo_config),
                            '--out', str(tmp_path / 'out')],
            'study': [str(write_study(tmp_path, '  wind_scale: [1.0]\n').resolve()),
                      '--out', str(tmp_path / 'out')]}[tool]
    if tool == 'study':
        Path(args[0]).write_text(Path(args[0]).read_text().replace(str(PAPER_MISSION),
                                                                   str(typo_config)))
    result = run(tool, *args, cwd=tmp_path)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and TYPO in lines[0], result.stderr
    assert not (tmp_path / 'out').exists()


def test_every_shipped_config_and_study_is_valid():
    for path in sorted(CONFIG_DIR.glob('*.yaml')):
        result = run('offline_runner', '--config', str(path), '--check', cwd=CONFIG_DIR)
        assert result.returncode == 0, result.stderr
    studies = sorted((CONFIG_DIR / 'studies').glob('*.yaml'))
    assert len(studies) >= 3
    for path in studies:
        assert load_study(path).cells


def test_a_chunk_row_equals_the_seed_flown_alone(tmp_path):
    """Rows do not depend on the chunk: each seed of a chunk equals its flight alone."""
    short = tmp_path / 'short.yaml'
    short.write_text(PAPER_MISSION.read_text().replace(
        PAPER_WAYPOINTS, 'waypoints: [0.0, 0.0, 1.0,  0.5, 0.0, 1.0]'))
    path = tmp_path / 'study.yaml'
    path.write_text('config: short.yaml\nseeds: {start: 5, count: 3}\n'
                    'axes:\n  wind_scale: [2.0]\n')
    plan = load_study(path)
    (cell, seeds), = missing_chunks(plan, {}, 3)
    together = fly_chunk(cell.study, seeds)
    for i, seed in enumerate(seeds):
        alone = fly_chunk(cell.study, [seed])
        for name, values in together.items():
            np.testing.assert_array_equal(values[i:i + 1], alone[name], err_msg=name)


def test_missing_chunks_skip_the_seeds_on_disk(tmp_path):
    plan = load_study(write_study(tmp_path, '  wind_scale: [1.0, 2.0]\n',
                                  '{start: 10, count: 7}'))
    first, second = plan.cells
    chunks = missing_chunks(plan, {first.key: {10, 11, 14}}, 3)
    assert [(c.index, s) for c, s in chunks] == [
        (0, [12, 13]), (0, [15, 16]), (1, [10, 11, 12]), (1, [13, 14]), (1, [15, 16])]
    assert second.key != first.key
