"""
The README, the documents and the package READMEs stay true to the code.

- every generated block (``<!-- name:begin -->`` ... ``<!-- name:end -->``) matches its
  generator: the parameter tables exactly; the study tables (1000 missions a row, far too long
  to fly in a test) in their form, the generator run on a two-mission study, and in the
  columns the test can compute itself;
- every relative link and image resolves, anchors included;
- every figure names the command that made it, and the paper mission's figures are what
  today's code draws (an offline flight, then ``analyze --history``);
- every how-to block of the README runs as written, with three stand-ins: a long flight of
  ``scripts/run_mission.sh`` goes as far as its checks of the flags and the config (it then
  refuses an output folder that is not empty, exit 2), and ``ros2`` / ``rviz2`` (not on the
  PyPI wheels) are checked against the node, parameter, topic and file names they use;
- the README's order and length, each document's opening summary, each package's README
  (executables, modules) and package.xml description.
"""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path
import re
import shlex
import subprocess
import sys

from matplotlib.image import imread
from mission_runner.mission_config import MissionConfig
import numpy as np
import pytest
from quad_common.params import load_params_file, node_values, resolve
from quad_common.topics import TOPIC_TYPES
from quad_sim.quad_sim_node import QuadSimNode
from quad_sim.sim_run_params import SIM_NODE_PARAMS
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from smc_guidance.attitude_pd import ATTITUDE_NODE_PARAMS
from smc_guidance.attitude_pd_node import AttitudePdNode
from smc_guidance.guidance_factory import GUIDANCE_NODE_PARAMS
from smc_guidance.smc_guidance_node import SmcGuidanceNode
from waypoint_manager.mission_progress import WAYPOINT_NODE_PARAMS
from waypoint_manager.waypoint_manager_node import WaypointManagerNode
import yaml

REPO = Path(__file__).resolve().parent.parent
README = REPO / 'README.md'
DOCS = sorted((REPO / 'docs').glob('*.md'))
PACKAGES = sorted(p.parent for p in (REPO / 'src').glob('*/package.xml'))
PACKAGE_READMES = [p / 'README.md' for p in PACKAGES]
ALL_DOCS = [README, *DOCS, *PACKAGE_READMES]
FENCE = re.compile(r'^```.*?^```', re.S | re.M)
LINK = re.compile(r'!?\[[^\]]*\]\(([^)\s]+)\)')
IMAGE = re.compile(r'!\[[^\]]*\]\(([^)\s]+)\)')
BLOCK = re.compile(r'<!-- ([a-z0-9-]+):begin -->\n(.*?)<!-- \1:end -->', re.S)
NODES = {'quad_sim_node': (QuadSimNode, SIM_NODE_PARAMS),
         'waypoint_manager_node': (WaypointManagerNode, WAYPOINT_NODE_PARAMS),
         'smc_guidance_node': (SmcGuidanceNode, GUIDANCE_NODE_PARAMS),
         'attitude_pd_node': (AttitudePdNode, ATTITUDE_NODE_PARAMS)}
# A figure's command: a code span that starts like one of these (a script or an executable).
COMMAND_START = ('scripts/', 'python scripts/', 'analyze', 'install/', 'monte_carlo')
FIGURES_OF_THE_PAPER_MISSION = ('fig3_path_3d', 'fig4_phase_plane_x', 'fig5_phase_plane_y',
                                'fig6_phase_plane_z', 'fig7_landing_band',
                                'fig8_control_inputs', 'sliding_vs_reference', 'wind')


def prose(path: Path) -> str:
    """Return the Markdown of ``path``, its fenced code blocks blanked (line count kept)."""
    text = path.read_text()
    return FENCE.sub(lambda m: '\n' * m.group(0).count('\n'), text)


def slug(heading: str) -> str:
    """Return GitHub's anchor of a heading: lower case, punctuation dropped, spaces to '-'."""
    text = heading.strip().lower()
    text = re.sub(r'[^\w\- ]', '', text)
    return text.replace(' ', '-')


def anchors(path: Path) -> set[str]:
    """Return the anchors of every heading of ``path`` (a repeated one gets -1, -2, ...)."""
    seen: dict[str, int] = {}
    found = set()
    for line in prose(path).splitlines():
        match = re.match(r'#{1,6} (.*)', line)
        if not match:
            continue
        base = slug(match.group(1))
        count = seen.get(base, 0)
        seen[base] = count + 1
        found.add(base if count == 0 else f'{base}-{count}')
    return found


def table_rows(text: str) -> list[list[str]]:
    """Return the cells of every Markdown table row of ``text`` (escaped pipes kept)."""
    rows = []
    for line in text.splitlines():
        if line.startswith('|'):
            cells = re.split(r'(?<!\\)\|', line.strip())[1:-1]
            rows.append([c.strip() for c in cells])
    return rows


def load_script(name: str):
    """Import ``scripts/<name>.py`` as a module (the scripts are not a package)."""
    spec = importlib.util.spec_from_file_location(name, REPO / 'scripts' / f'{name}.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run(args, cwd: Path = REPO, env=None, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


def doc_blocks() -> dict[str, tuple[Path, str]]:
    blocks = {}
    for path in ALL_DOCS:
        for match in BLOCK.finditer(path.read_text()):
            blocks[match.group(1)] = (path, match.group(2))
    return blocks


# ---------------------------------------------------------------- generated blocks

def test_the_parameter_tables_are_generated_from_the_schemas():
    table = run([sys.executable, REPO / 'scripts/param_table.py'])
    assert table.returncode == 0, table.stderr
    path, block = doc_blocks()['param-table']
    assert block == table.stdout, f'{path.name}: stale: run python scripts/param_table.py --write'


@pytest.fixture(scope='module')
def small_studies(tmp_path_factory, ros_executable):
    """Run the three study generators, each on a two-mission study (a few seconds)."""
    base = tmp_path_factory.mktemp('studies')
    monte = run([ros_executable('mission_runner', 'monte_carlo'), '--runs', 2, '--seed', 0,
                 '--workers', 1, '--out', base / 'monte_carlo'])
    assert monte.returncode == 0, monte.stderr
    rates = run([sys.executable, REPO / 'scripts/inner_loop_study.py', 'rates', '--runs', 2,
                 '--rates', 500, '--winds', 1, '--workers', 1, '--out', base / 'rates'])
    assert rates.returncode == 0, rates.stderr
    ablation = run([sys.executable, REPO / 'scripts/inner_loop_study.py', 'ablation',
                    '--runs', 2, '--rows', 0, '--workers', 1, '--out', base / 'ablation'])
    assert ablation.returncode == 0, ablation.stderr
    return {name: json.loads((base / name / f'{name}.json').read_text())
            for name in ('monte_carlo', 'rates', 'ablation')}


def assert_same_form(block: str, generated: str, name: str) -> list[list[str]]:
    """Assert the block's table has the generator's header and width; return its rows."""
    doc_rows, gen_rows = table_rows(block), table_rows(generated)
    assert doc_rows[:2] == gen_rows[:2], f'{name}: the header differs from the generator output'
    for row in doc_rows[2:]:
        assert len(row) == len(gen_rows[0]), f'{name}: row {row[0]} has {len(row)} cells'
    return doc_rows[2:]


def test_the_controller_comparison_has_the_form_its_generator_prints(small_studies):
    compare = load_script('compare_controllers')
    result = small_studies['monte_carlo']
    generated = compare.table({(c, s): result for s, _ in compare.STUDIES for c in ('smc', 'pid')})
    rows = assert_same_form(doc_blocks()['comparison'][1], generated, 'comparison')
    expected = [[name, controller.upper()] for _, name in compare.STUDIES
                for controller in ('smc', 'pid')]
    assert [row[:2] for row in rows] == expected


def test_the_inner_loop_rates_table_has_the_form_its_generator_prints(small_studies):
    study = load_script('inner_loop_study')
    rows = assert_same_form(doc_blocks()['inner-loop-rates'][1],
                            study.rates_table(small_studies['rates']), 'inner-loop-rates')
    config = MissionConfig.from_file(REPO / 'config/paper_mission.yaml')
    for row in rows:   # K_d h / J_xx, computed here from the paper config
        rate = float(row[1])
        assert row[2] == f'{config.attitude.kd / rate / config.plant.inertia[0]:.3f}', row


def test_the_ablation_table_has_the_form_its_generator_prints(small_studies):
    study = load_script('inner_loop_study')
    rows = assert_same_form(doc_blocks()['inner-loop-ablation'][1],
                            study.ablation_table(small_studies['ablation']),
                            'inner-loop-ablation')
    assert [row[0] for row in rows] == [name for name, _ in study.ABLATION]


def test_every_generated_block_is_checked():
    checked = {'param-table', 'comparison', 'inner-loop-rates', 'inner-loop-ablation'}
    unchecked = set(doc_blocks()) - checked
    assert not unchecked, f'generated blocks with no check in test_docs.py: {sorted(unchecked)}'


# ---------------------------------------------------------------- links and figures

@pytest.mark.parametrize('path', ALL_DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_and_image_resolves(path):
    broken = []
    for target in LINK.findall(prose(path)):
        if re.match(r'[a-z]+:', target):
            continue   # http(s), mailto: not ours to check offline
        file_part, _, anchor = target.partition('#')
        resolved = (path.parent / file_part).resolve() if file_part else path
        if not resolved.exists():
            broken.append(f'{target}: no such file')
        elif anchor and (resolved.suffix != '.md' or anchor not in anchors(resolved)):
            broken.append(f'{target}: no heading #{anchor}')
    assert not broken, f'{path.relative_to(REPO)}: ' + '; '.join(broken)


@pytest.mark.parametrize('path', [README, *DOCS], ids=lambda p: p.name)
def test_every_figure_names_the_command_that_made_it(path):
    lines = prose(path).splitlines()
    missing = []
    for number, line in enumerate(lines):
        for image in IMAGE.findall(line):
            after = [line]
            for following in lines[number + 1:number + 14]:
                if following.startswith('#'):
                    break
                after.append(following)
            spans = re.findall(r'`([^`]+)`', '\n'.join(after))
            if not any(span.startswith(COMMAND_START) for span in spans):
                missing.append(image)
    assert not missing, f'{path.name}: no command written under {sorted(set(missing))}'


def same_pixels(made: Path, shown: Path) -> bool:
    first, second = imread(made), imread(shown)
    return first.shape == second.shape and bool(np.array_equal(first, second))


@pytest.mark.parametrize('config, seed, figures', [
    ('paper_mission', 0, {name: name for name in FIGURES_OF_THE_PAPER_MISSION}),
    ('lawnmower', 0, {'fig3_path_3d': 'lawnmower_fig3_path_3d'}),
])
def test_the_flight_figures_are_what_todays_code_draws(tmp_path, ros_executable, config, seed,
                                                       figures):
    config_file = REPO / 'config' / f'{config}.yaml'
    flight = run([REPO / 'scripts/fly_offline.sh', '--config', config_file, '--seed', seed,
                  '--out', tmp_path / 'flight'])
    assert flight.returncode == 0, flight.stderr
    drawn = run([ros_executable('mission_analysis', 'analyze'), '--history',
                 tmp_path / 'flight/history.npz', '--config', config_file,
                 '--out', tmp_path / 'analysis'])
    assert drawn.returncode == 0, drawn.stderr
    differ = [shown for made, shown in figures.items()
              if not same_pixels(tmp_path / 'analysis' / f'{made}.png',
                                 REPO / 'docs/figures' / f'{shown}.png')]
    assert not differ, (f'docs/figures {differ} differ from what the code draws now: regenerate '
                        'them with the command written under them')


# ---------------------------------------------------------------- the README's how-tos

SHIMS = r"""
set -eo pipefail
scripts/run_mission.sh() {   # a long flight: as far as the flags and the config are checked
    local said rc=0
    said=$("$QUAD_DOCS_REPO/scripts/run_mission.sh" "$@" --out "$QUAD_DOCS_FULL" 2>&1) || rc=$?
    if [ "$rc" -ne 2 ] || ! grep -q 'exists and is not empty' <<<"$said"; then
        echo "scripts/run_mission.sh $*: refused before the output check (exit $rc): $said" >&2
        return 1
    fi
}
ros2() { printf '%q ' ros2 "$@" >>"$QUAD_DOCS_CALLS"; echo >>"$QUAD_DOCS_CALLS"; }
rviz2() { printf '%q ' rviz2 "$@" >>"$QUAD_DOCS_CALLS"; echo >>"$QUAD_DOCS_CALLS"; }
"""


def howto_blocks() -> list[tuple[str, str]]:
    text = README.read_text()
    section = text.split('\n## How-tos\n', 1)[1].split('\n## ', 1)[0]
    blocks = []
    for part in re.split(r'\n### ', section)[1:]:
        title = part.splitlines()[0]
        blocks += [(title, code) for code in re.findall(r'```bash\n(.*?)```', part, re.S)]
    return blocks


@pytest.fixture(scope='module')
def workdir(tmp_path_factory):
    """Make a folder that looks like the repository, with a real run of the paper mission."""
    env = dict(os.environ)
    env.pop('ROS_DOMAIN_ID', None)   # run_mission.sh picks a free one of its own
    # Built here first, so that the scripts' set-up in the look-alike folder has nothing to do.
    ready = run(['bash', '-c', 'source scripts/setup_env.sh'], env=env)
    assert ready.returncode == 0, ready.stderr
    work = tmp_path_factory.mktemp('howto')
    for entry in REPO.iterdir():
        if entry.name not in ('runs', '.git'):
            (work / entry.name).symlink_to(entry)
    full = tmp_path_factory.mktemp('not_empty')
    (full / 'a_file').write_text('an output folder that is not empty\n')
    flight = run([REPO / 'scripts/run_mission.sh', '--seed', 0, '--out', work / 'runs/paper0'],
                 env=env)
    assert flight.returncode == 0, flight.stdout + flight.stderr
    printed = re.search(r'```text\n(.*?)```', README.read_text(), re.S).group(1)
    for line in printed.splitlines():   # what the README says it prints, but for elisions
        if '...' not in line and 'pid' not in line:
            assert line in flight.stdout + flight.stderr, f'run_mission.sh no longer prints {line}'
    return {'work': work, 'full': full}


def check_ros2_call(words: list[str], work: Path) -> None:
    """Check one ``ros2``/``rviz2`` command of the how-tos against the code's names."""
    if words[0] == 'rviz2':
        assert words[1] == '-d' and (work / words[2]).is_file(), words
        return
    verb = words[1:3]
    if verb == ['param', 'set']:
        node_name, name, value = words[3].lstrip('/'), words[4], yaml.safe_load(words[5])
        node_class, _ = NODES[node_name]
        context = Context()
        rclpy.init(context=context)
        node = None
        try:
            node = node_class(context=context)
            outcome = node.set_parameters([Parameter(name, value=value)])[0]
        finally:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown(context=context)
        assert outcome.successful, f'{words}: {outcome.reason}'
    elif verb == ['param', 'describe']:
        specs = NODES[words[3].lstrip('/')][1]
        assert words[4] in {spec.name for spec in specs}, words
    elif verb == ['topic', 'echo']:
        assert words[3] in TOPIC_TYPES, words
    elif verb == ['bag', 'info'] or verb == ['bag', 'play']:
        assert (work / words[3] / 'metadata.yaml').is_file(), words
    elif verb == ['pkg', 'executables']:
        assert any((REPO / 'install' / words[3] / 'lib' / words[3]).iterdir()), words
    elif words[1] == 'run':
        package, executable, rest = words[2], words[3], words[4:]
        assert os.access(REPO / 'install' / package / 'lib' / package / executable, os.X_OK)
        files = [work / rest[i + 1] for i, w in enumerate(rest) if w == '--params-file']
        merged: dict = {}
        for path in files:
            for node, values in load_params_file(path).items():
                merged.setdefault(node, {}).update(values)
        resolve(NODES[executable][1], node_values(merged, executable), executable)
    else:
        pytest.fail(f'no check in test_docs.py for the README command {shlex.join(words)}')


@pytest.mark.parametrize('title, code', howto_blocks(), ids=[t for t, _ in howto_blocks()])
def test_the_readme_howto_runs_as_written(workdir, ros_env, tmp_path, title, code):
    calls = tmp_path / 'ros2_calls.txt'
    calls.write_text('')
    env = dict(ros_env, QUAD_DOCS_REPO=str(REPO), QUAD_DOCS_FULL=str(workdir['full']),
               QUAD_DOCS_CALLS=str(calls))
    result = run(['bash', '-c', SHIMS + code], cwd=workdir['work'], env=env, timeout=900)
    assert result.returncode == 0, f'{title}:\n{code}\n{result.stdout}\n{result.stderr}'
    for line in calls.read_text().splitlines():
        check_ros2_call(shlex.split(line), workdir['work'])


def test_the_howtos_are_run():
    titles = [title for title, _ in howto_blocks()]
    for subject in ('waypoints', 'Watch', 'Replay', 'offline', 'Monte Carlo', 'simulator',
                    'ROS 2 install'):
        assert any(subject in title for title in titles), f'no how-to block for {subject}'


# ---------------------------------------------------------------- structure

def test_the_readme_is_a_front_door():
    text = README.read_text()
    assert len(text.splitlines()) <= 300
    headings = re.findall(r'^## (.*)$', prose(README), re.M)
    assert headings == ['The two commands', 'The node graph', 'How-tos', 'Layout', 'Documents']
    intro = text.split('\n## ', 1)[0]
    assert IMAGE.search(intro), 'the README opens without its picture'
    graph = text.split('\n## The node graph\n', 1)[1].split('\n## ', 1)[0]
    mermaid = re.search(r'```mermaid\n(.*?)```', graph, re.S).group(1)
    for topic, kind in TOPIC_TYPES.items():
        if topic != '/clock':   # every node reads it: said under the graph's heading
            assert topic in mermaid, f'{topic} is not in the node graph'
    short_types = {kind.replace('/msg/', '/') for kind in TOPIC_TYPES.values()}
    for kind in re.findall(r'\b[a-z_]+_msgs/\w+', mermaid):
        assert kind in short_types, f'{kind} is no type of the topic contract'
    for topic, kind in re.findall(r'(/[a-z_/]+)(?:<br/>| )([a-z_]+_msgs/\w+)', mermaid):
        assert TOPIC_TYPES[topic] == kind.replace('/', '/msg/'), f'{topic} is no {kind}'
    documents = text.split('\n## Documents\n', 1)[1]
    listed = set(re.findall(r'\]\(docs/([a-z_]+\.md)\)', documents))
    assert listed == {p.name for p in DOCS}, 'the Documents table misses a document'
    layout = text.split('\n## Layout\n', 1)[1].split('\n## ', 1)[0]
    for package in PACKAGES:
        assert f'[`{package.name}`](src/{package.name}/README.md)' in layout, package.name


@pytest.mark.parametrize('path', DOCS, ids=lambda p: p.name)
def test_every_document_opens_with_a_summary(path):
    lines = path.read_text().splitlines()
    assert lines[0].startswith('# ') and lines[1] == '', path.name
    opening = lines[2]
    assert opening and not opening.startswith(('#', '|', '- ', '```', '<', '!')), \
        f'{path.name} opens with no summary paragraph'


@pytest.mark.parametrize('package', PACKAGES, ids=lambda p: p.name)
def test_every_package_readme_names_its_executables_and_real_modules(package):
    text = (package / 'README.md').read_text()
    setup = (package / 'setup.py').read_text()
    scripts = set(re.findall(r"'(\w+) = [\w.]+:main'", setup))
    section = text.split('## Executables', 1)[1].split('\n## ', 1)[0]
    listed = {row[0].strip('`') for row in table_rows(section)[2:]}
    assert listed == scripts, f'{package.name}/README.md executables {listed} != {scripts}'
    modules = {p.name for p in (package / package.name).glob('*.py')}
    named = set(re.findall(r'`(\w+\.py)`', text))
    assert named and named <= modules, f'{package.name}/README.md names {named - modules}'


@pytest.mark.parametrize('package', PACKAGES, ids=lambda p: p.name)
def test_every_package_xml_describes_its_package_in_a_sentence(package):
    xml = (package / 'package.xml').read_text()
    description = ' '.join(re.search(r'<description>(.*?)</description>', xml, re.S)
                           .group(1).split())
    assert description[0].isupper() and description.endswith('.'), description
    assert len(description.split()) >= 8, description
