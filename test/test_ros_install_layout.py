"""
The workspace on a full ROS 2 Jazzy install (Ubuntu 24.04, ``/opt/ros/jazzy``).

Stood in for by one built here from the same PyPI wheels, in the layout of the Ubuntu packages:.

- a "system" Python 3.12 with a prefix of its own (the interpreter, the standard library
  linked in) whose site-packages hold numpy 1.26.4 and PyYAML 6.0.1, Ubuntu 24.04's
  python3-numpy and python3-yaml, and the flake8, pydocstyle and flake8 plugins that
  ros-dev-tools installs (python3-flake8-*, at the versions requirements-ros.txt pins for
  Ubuntu 24.04), with setuptools 68.1.2 (python3-setuptools); externally managed as Ubuntu's
  is (PEP 668: an ``EXTERNALLY-MANAGED`` file beside its standard library), so a ``pip
  install`` into it fails, and built from outside (``pip --target``, as apt would);
- ``opt/ros/jazzy``: the ROS packages installed under that prefix (``lib/python3.12/
  site-packages``, ``lib/*.so``, ``share/``) and a ``setup.bash`` putting them on PYTHONPATH,
  LD_LIBRARY_PATH, AMENT_PREFIX_PATH and PATH, as the real one does;
- a ``ros2`` whose ``run`` starts the node as its child, as ros2run 0.32 does
  (``support/ros2_cli_standin.py``);
- a pytest plugin registered by entry point on that PYTHONPATH with launch_testing's hook
  ``pytest_pycollect_makemodule(path, parent)``, which pytest 9 refuses.

A copy of this workspace sets itself up there (``QUAD_ROS_SETUP``, ``QUAD_PYTHON``); then each
test checks one thing a user of such an install meets: the Python libraries in use (and that
the set-up installed nothing into the system Python), the numpy names the code uses (all in
numpy 1.26.4), the lint tests with the system's flake8 plugins, a node killed by the pid the
mission script printed and started again with the command it printed, and the test command.
"""

from __future__ import annotations

import ast
import os
from pathlib import Path
import re
import shutil
import signal
import subprocess
import sys

import pytest
from support.environment import caller_environment, SETUP_CHOICES
from support.processes import LoggedProcess, logs
from support.waiting import file_text, wait_until

SYSTEM_PINS = ('numpy==1.26.4', 'PyYAML==6.0.1',   # Ubuntu 24.04's python3-numpy, python3-yaml
               'setuptools==68.1.2')                # python3-setuptools (pkg_resources)
STEP_TIMEOUT_S = 900.0   # a set-up or pip run: ~1-3 min here; generous for a loaded CI machine
RUN_TIMEOUT_S = 400.0    # a lockstep mission, as in test_restarts.py
# A line or a process exit that follows an event the test waited for (a start, a SIGKILL):
# within a second idle; generous for a loaded 2-core machine.
LINE_TIMEOUT_S = 60.0
# Variables of this test run's environment that a fresh shell on the ROS install lacks.
OUTER_VARIABLES = ('VIRTUAL_ENV', 'PYTHONPATH', 'AMENT_PREFIX_PATH', 'LD_LIBRARY_PATH',
                   'COLCON_PREFIX_PATH', 'CMAKE_PREFIX_PATH', 'ROS_DISTRO', 'ROS_VERSION',
                   'ROS_PYTHON_VERSION', 'PYTEST_DISABLE_PLUGIN_AUTOLOAD', 'PYTEST_PLUGINS',
                   'PYTEST_ADDOPTS', '_ROS_WHEELS_BOOTSTRAP_COMPLETE', 'ROS_DOMAIN_ID')


def run(args: list, env: dict, cwd: Path, timeout: float = STEP_TIMEOUT_S):
    return subprocess.run([str(a) for a in args], env=env, cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


def checked(args: list, env: dict, cwd: Path) -> str:
    """Run a step of building the stand-in; fail the test with its output if it fails."""
    result = run(args, env, cwd)
    if result.returncode != 0:
        pytest.fail(f'building the stand-in install: {args} exited {result.returncode}:\n'
                    f'{result.stdout}\n{result.stderr}', pytrace=False)
    return result.stdout


def python312_prefix(env: dict) -> Path:
    """Return the installation prefix of a Python 3.12 (this one, ``python3.12``, or pyenv's)."""
    probe = 'import sys; print(sys.base_prefix if sys.version_info[:2] == (3, 12) else "")'
    candidates = [[sys.executable], ['python3.12']]
    pyenv = shutil.which('pyenv', path=env.get('PATH'))
    if pyenv:
        root = run([pyenv, 'root'], env, Path.cwd()).stdout.strip()
        candidates += [[str(p)] for p in sorted(Path(root).glob('versions/3.12*/bin/python3.12'))]
    for command in candidates:
        try:
            found = run([*command, '-c', probe], env, Path.cwd(), 60).stdout.strip()
        except OSError:
            continue
        if found:
            return Path(found)
    pytest.fail('no Python 3.12 found (ROS 2 Jazzy on Ubuntu 24.04 is built for it)',
                pytrace=False)


def system_lint_pins(repo_root: Path) -> list[str]:
    """Return the flake8 tools requirements-ros.txt pins: what ros-dev-tools brings by apt."""
    return [line.strip() for line in (repo_root / 'requirements-ros.txt').read_text().splitlines()
            if re.match(r'(flake8|pycodestyle|pyflakes|mccabe|pydocstyle|snowballstemmer)\S*==',
                        line)]


def make_pip(base: Path, root: Path, env: dict) -> Path:
    """
    Return the pip of a venv of ``base``, the installer that lays out the stand-in.

    A venv is never externally managed, and it installs into other places with ``--target``
    and ``--prefix``, which PEP 668 leaves to the installer, as apt installs into /usr.
    """
    checked([base / 'bin' / 'python3.12', '-m', 'venv', root], env, root.parent)
    return root / 'bin' / 'pip'


def make_system_python(base: Path, root: Path, pip: Path, repo_root: Path, env: dict) -> Path:
    """
    Return a Python of its own prefix ``root``, externally managed as Ubuntu's is.

    ``base``'s interpreter and standard library (linked), the PEP 668 marker beside them, and a
    site-packages holding what Ubuntu's packages would (SYSTEM_PINS and the lint tools),
    installed by ``pip`` from outside.
    """
    (root / 'bin').mkdir(parents=True)
    python = root / 'bin' / 'python3.12'
    shutil.copy2(base / 'bin' / 'python3.12', python)
    (root / 'lib' / 'python3.12').mkdir(parents=True)
    for entry in (base / 'lib').glob('libpython3*'):
        (root / 'lib' / entry.name).symlink_to(entry)
    for entry in (base / 'lib' / 'python3.12').iterdir():
        if entry.name not in ('site-packages', 'EXTERNALLY-MANAGED'):
            (root / 'lib' / 'python3.12' / entry.name).symlink_to(entry)
    (root / 'lib' / 'python3.12' / 'EXTERNALLY-MANAGED').write_text(
        '[externally-managed]\nError=The stand-in system Python is managed by its test.\n')
    site = checked([python, '-c', 'import site; print(site.getsitepackages()[0])'], env,
                   root).strip()
    Path(site).mkdir(parents=True, exist_ok=True)
    checked([pip, 'install', '--quiet', '--no-deps', '--target', site,
             *SYSTEM_PINS, *system_lint_pins(repo_root)], env, root)
    return python


def make_ros_install(python: Path, pip: Path, prefix: Path, repo_root: Path, env: dict) -> Path:
    """
    ``prefix`` laid out as /opt/ros/jazzy from the ROS wheels of constraints.txt.

    Returns its setup.bash.
    """
    wheels = [line.strip() for line in (repo_root / 'constraints.txt').read_text().splitlines()
              if line.startswith('ros-') and not line.startswith('ros-wheels-bootstrapper')]
    checked([pip, 'install', '--quiet', '--no-deps', '--no-warn-script-location',
             '--prefix', prefix, *wheels], env, prefix.parent)
    site = prefix / 'lib' / 'python3.12' / 'site-packages'
    assert (site / 'rclpy').is_dir(), f'the ROS wheels did not install into {site}'
    # The ros2 CLI, run by the system Python (its shebang) as /opt/ros/jazzy/bin/ros2 is.
    (prefix / 'bin').mkdir(exist_ok=True)
    ros2 = prefix / 'bin' / 'ros2'
    ros2.write_text(f'#!{python}\n'
                    + (repo_root / 'test/support/ros2_cli_standin.py').read_text())
    ros2.chmod(0o755)
    # launch_testing's pytest plugin, registered by entry point.
    shutil.copy(repo_root / 'test/support/launch_testing_standin.py', site)
    info = site / 'launch_testing-1.8.0.dist-info'
    info.mkdir()
    (info / 'METADATA').write_text('Metadata-Version: 2.1\nName: launch_testing\n'
                                   'Version: 1.8.0\n')
    (info / 'entry_points.txt').write_text('[pytest11]\nlaunch_testing = launch_testing_standin\n')
    # The libraries the wheels carry (ros_*.libs) are the system's (apt's) on Ubuntu.
    libraries = ':'.join([str(prefix / 'lib'), *map(str, sorted(site.glob('ros_*.libs')))])
    setup = prefix / 'setup.bash'
    setup.write_text(f'''# Stand-in for /opt/ros/jazzy/setup.bash: the same variables.
export ROS_DISTRO=jazzy ROS_VERSION=2 ROS_PYTHON_VERSION=3
export AMENT_PREFIX_PATH="{prefix}${{AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}}"
export PYTHONPATH="{site}${{PYTHONPATH:+:$PYTHONPATH}}"
export LD_LIBRARY_PATH="{libraries}${{LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}}"
export PATH="{prefix}/bin:$PATH"
''')
    (prefix / 'local_setup.bash').write_text(f'source {setup}\n')   # colcon looks for it
    return setup


def copy_workspace(repo_root: Path, dest: Path, env: dict) -> None:
    """
    Copy the workspace's files as a fresh clone has them (tracked and new, not ignored).

    The copy is a git repository of its own with those files added, as a clone is: the whole
    test command run on the stand-in runs this module too, which copies that copy (without
    it, the copy was no git checkout and every test here failed at set-up there).
    """
    listed = checked(['git', 'ls-files', '-z', '--cached', '--others', '--exclude-standard'],
                     env, repo_root)
    for name in filter(None, listed.split('\0')):
        source = repo_root / name
        if source.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, dest / name)
    checked(['git', 'init', '-q'], env, dest)
    checked(['git', 'add', '-A'], env, dest)


def system_files(prefix: Path) -> dict[str, float]:
    """Return every file under the system prefix with its modification time."""
    return {str(path): path.lstat().st_mtime for path in sorted(prefix.rglob('*'))
            if '__pycache__' not in path.parts}


class RosInstall:
    """The stand-in install, the workspace copy set up on it, and a shell's environment."""

    def __init__(self, root: Path, repo_root: Path) -> None:
        self.repo_root = repo_root
        self.ros = {}
        base = python312_prefix(self.env)
        self.pip = make_pip(base, root / 'installer', self.env)
        self.python = make_system_python(base, root / 'usr', self.pip, repo_root, self.env)
        self.site = Path(checked([self.python, '-c', 'import site; '
                                  'print(site.getsitepackages()[0])'], self.env, root).strip())
        self.prefix = root / 'opt' / 'ros' / 'jazzy'
        self.prefix.mkdir(parents=True)
        setup = make_ros_install(self.python, self.pip, self.prefix, repo_root, self.env)
        self.system_files = system_files(root / 'usr')
        self.ros = {'QUAD_ROS_SETUP': str(setup), 'QUAD_PYTHON': str(self.python)}
        self.ws = root / 'ws'
        copy_workspace(repo_root, self.ws, self.env)
        self.setup = self.shell('true')

    @property
    def env(self) -> dict:
        """
        Return a fresh shell's environment (taken now: it carries the running test's marks).

        With QUAD_ROS_SETUP and QUAD_PYTHON naming the stand-in once it is built (the caller's
        are not ours to use here) and none of our run choices (support.environment).
        """
        env = {k: v for k, v in caller_environment().items()
               if k not in OUTER_VARIABLES + SETUP_CHOICES}
        env['PATH'] = os.pathsep.join(p for p in env['PATH'].split(os.pathsep)
                                      if p and not Path(p).resolve().is_relative_to(
                                          self.repo_root))
        return {**env, **self.ros}

    def shell(self, command: str, timeout: float = STEP_TIMEOUT_S):
        """``command`` in a bash that sourced the workspace's setup_env.sh (its output kept)."""
        return run(['bash', '-c', f'source scripts/setup_env.sh && {command}'], self.env,
                   self.ws, timeout)


@pytest.fixture(scope='module')
def ros_install(tmp_path_factory, repo_root) -> RosInstall:
    return RosInstall(tmp_path_factory.mktemp('ros_install'), repo_root)


def test_set_up_keeps_the_system_numpy_and_pyyaml(ros_install):
    assert ros_install.setup.returncode == 0, ros_install.setup.stderr
    result = ros_install.shell('python -c "import numpy, yaml, rclpy; '
                               'print(numpy.__version__, numpy.__file__); '
                               'print(yaml.__version__, yaml.__file__); print(rclpy.__file__)"')
    assert result.returncode == 0, result.stderr
    numpy_line, yaml_line, rclpy_line = result.stdout.split('\n')[:3]
    assert numpy_line.startswith(f'1.26.4 {ros_install.site}/'), numpy_line
    assert yaml_line.startswith(f'6.0.1 {ros_install.site}/'), yaml_line
    assert rclpy_line.startswith(f'{ros_install.prefix}/'), rclpy_line
    venv_site = ros_install.ws / '.venv' / 'lib' / 'python3.12' / 'site-packages'
    system_names = {re.split('==', pin)[0].lower().replace('-', '_')
                    for pin in (*SYSTEM_PINS, *system_lint_pins(ros_install.repo_root))}
    second = sorted(p.name for p in venv_site.iterdir()
                    if p.name.lower().split('-')[0] in system_names
                    or re.match(r'(numpy|yaml|flake8|pycodestyle|pyflakes|pydocstyle)([_.]|$)',
                                p.name, re.I))
    assert not second, f'pip put a second copy of a system package into .venv: {second}'


def test_set_up_installs_nothing_into_the_externally_managed_system_python(ros_install):
    assert ros_install.setup.returncode == 0, ros_install.setup.stderr
    # The marker works: pip refuses to install into the system Python, as on Ubuntu 24.04.
    refused = run([ros_install.pip, '--python', ros_install.python, 'install', 'numpy==1.26.4'],
                  ros_install.env, ros_install.ws, 120)
    assert refused.returncode != 0 and 'externally-managed-environment' in refused.stderr, \
        refused.stdout + refused.stderr
    changed = sorted(set(system_files(ros_install.python.parents[1]).items())
                     ^ set(ros_install.system_files.items()))
    assert not changed, f'the set-up changed the system Python: {changed[:20]}'


def numpy_names(path: Path) -> set[str]:
    """
    Return the dotted numpy names ``path`` uses: ``np.linalg.norm`` -> ``linalg.norm``.

    Attribute chains on a name bound by ``import numpy [as x]`` or ``from numpy[.sub] import``.
    """
    tree = ast.parse(path.read_text(), str(path))
    aliases, names = {}, set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            aliases.update({(a.asname or a.name): a.name[len('numpy'):].lstrip('.')
                            for a in node.names if a.name.split('.')[0] == 'numpy'})
        elif isinstance(node, ast.ImportFrom) and (node.module or '').split('.')[0] == 'numpy':
            sub = node.module[len('numpy'):].lstrip('.')
            for a in node.names:
                aliases[a.asname or a.name] = f'{sub}.{a.name}'.lstrip('.')
                names.add(aliases[a.asname or a.name])
    for node in ast.walk(tree):
        chain = []
        while isinstance(node, ast.Attribute):
            chain.insert(0, node.attr)
            node = node.value
        if chain and isinstance(node, ast.Name) and node.id in aliases:
            names.add('.'.join(filter(None, [aliases[node.id], *chain])))
    return names


def test_every_numpy_name_the_code_uses_exists_in_ubuntu_s_numpy_1_26(ros_install):
    # numpy 2 added names (np.trapezoid, ...); the pinned numpy 2.x has them, Ubuntu's 1.26.4
    # does not. Every name the workspace's code and tests use must resolve in the system's.
    files = [p for top in ('src', 'test', 'scripts')
             for p in (ros_install.repo_root / top).rglob('*.py')]
    used = sorted(set().union(*map(numpy_names, files)))
    assert 'random.default_rng' in used, used   # the collector finds the names (a known one)
    probe = ('import importlib, sys, numpy\n'
             'for name in sys.argv[1:]:\n'
             '    obj = numpy\n'
             '    for i, part in enumerate(name.split(".")):\n'
             '        try:\n'
             '            obj = getattr(obj, part)\n'
             '        except AttributeError:\n'
             '            try:\n'
             '                path = ".".join(["numpy", *name.split(".")[:i + 1]])\n'
             '                obj = importlib.import_module(path)\n'
             '            except ImportError:\n'
             '                print(numpy.__version__, name)\n'
             '                break\n')
    result = run([ros_install.python, '-c', probe, *used], ros_install.env, ros_install.ws, 120)
    assert result.returncode == 0, result.stderr
    assert not result.stdout, f'numpy names missing in the system numpy:\n{result.stdout}'


def test_the_lint_tests_pass_with_the_system_s_flake8_plugins(ros_install):
    # .venv's Python sees the system's flake8 and plugins (no copy of its own, see above) and
    # the ROS install's ament_flake8/ament_pep257; the lint tests of every package and of
    # test/ and scripts/ pass with them.
    where = ros_install.shell('python -c "import ament_flake8, flake8, flake8_docstrings, '
                              'flake8_quotes; print(ament_flake8.__file__); '
                              'print(flake8.__file__, flake8_docstrings.__file__, '
                              'flake8_quotes.__file__)"')
    assert where.returncode == 0, where.stderr
    ament_line, plugin_line = where.stdout.split('\n')[:2]
    assert ament_line.startswith(f'{ros_install.prefix}/'), ament_line
    assert all(p.startswith(f'{ros_install.site}/') for p in plugin_line.split()), plugin_line
    # importlib mode for the packages' ones: their file names repeat, as ROS packages' do.
    result = ros_install.shell('python -m pytest -q -p no:cacheprovider test/test_lint.py && '
                               'python -m pytest -q -p no:cacheprovider --import-mode=importlib '
                               'src/*/test/test_flake8.py src/*/test/test_pep257.py')
    output = result.stdout + result.stderr
    assert result.returncode == 0, output[-6000:]
    passed = [int(n) for n in re.findall(r'^(\d+) passed', output, re.M)]
    # test_lint.py: 5 plugins checked, flake8, pep257; then 7 packages x 2 tests
    assert passed == [7, 14], output[-3000:]


def node_processes(ws: Path, node: str) -> list[int]:
    """Pids of processes running the workspace's installed ``node`` (directly or by path)."""
    found = []
    for entry in Path('/proc').iterdir():
        try:
            argv = (entry / 'cmdline').read_bytes().decode(errors='replace').split('\0')
        except OSError:
            continue
        if any(arg.startswith(str(ws / 'install')) and arg.endswith(f'/{node}') for arg in argv):
            found.append(int(entry.name))
    return found


def test_killed_node_is_gone_and_its_restart_completes_the_mission(ros_install):
    node = 'waypoint_manager_node'
    ws, env = ros_install.ws, ros_install.env
    out = ws / 'runs' / 'restart'
    mission = LoggedProcess('run_mission.sh', [ws / 'scripts/run_mission.sh', '--seed', '0',
                                               '--out', out], env)
    restarted = None
    try:
        progress = out / 'logs' / f'{node}.log'
        assert 'w2 detected' in wait_until(lambda: file_text(progress),
                                           lambda text: 'w2 detected' in text, RUN_TIMEOUT_S), \
            logs(mission)
        assert mission.wait_for_line(f'started {node}, pid ', LINE_TIMEOUT_S), logs(mission)
        [pid] = re.findall(rf'started {node}, pid (\d+)', mission.log)
        os.kill(int(pid), signal.SIGKILL)
        # What the pid named is gone, and no copy of the node runs on (an orphan).
        left = wait_until(lambda: node_processes(ws, node), lambda pids: not pids,
                          LINE_TIMEOUT_S)
        assert not left, f'{node} still runs after SIGKILL to pid {pid}: {left}'
        assert mission.wait_for_line(f'{node} exited (status ', LINE_TIMEOUT_S), logs(mission)
        at = next(i for i, line in enumerate(mission.lines) if f'{node} exited' in line)
        # 137: SIGKILL; 'unknown' where bash's wait lost it (run_mission.sh's leader_status)
        assert re.search(rf'{node} exited \(status (137|unknown),', mission.lines[at]), \
            mission.lines[at]
        lines = wait_until(lambda: mission.lines, lambda got: len(got) > at + 1,
                           LINE_TIMEOUT_S)
        assert len(lines) > at + 1, logs(mission)
        command = lines[at + 1].strip()
        assert ' ros2 run waypoint_manager waypoint_manager_node ' in command, command
        restarted = LoggedProcess(node, ['bash', '-c', f'source {ws}/scripts/setup_env.sh && '
                                         f'exec env {command}'], env)
        assert mission.wait(RUN_TIMEOUT_S) == 0, logs(mission, restarted)
        assert f'{node} exited during the run and came back' in mission.log
        assert 'the analysis failed' not in mission.log, logs(mission)   # matplotlib, numpy 1.26
        assert restarted.wait_for_line('resuming the mission kept in', LINE_TIMEOUT_S), \
            logs(restarted)
        assert len(node_processes(ws, node)) == 1, logs(restarted)   # the restarted one
        # Ctrl-C to the restarted `ros2 run` reaches its node (passed on), which exits.
        assert restarted.interrupt(30) == 0, logs(restarted)
        assert not node_processes(ws, node)
    finally:
        for process in (restarted, mission):
            if process is not None:
                process.kill()


def test_the_test_command_runs_beside_the_ros_install_s_pytest_plugins(ros_install):
    # The stand-in's plugin is live: a pytest that loads the plugins it finds stops at once.
    bare = ros_install.shell('env -u PYTEST_DISABLE_PLUGIN_AUTOLOAD -u PYTEST_PLUGINS '
                             'python -m pytest --co -q test/test_readme.py')
    assert bare.returncode != 0 and 'PluginValidationError' in bare.stderr + bare.stdout, \
        bare.stdout + bare.stderr
    # The test command as it is; colcon's defaults file narrows its `colcon test` to one
    # package and the arguments its pytest to a few tests (all of them take ~10 min here).
    defaults = ros_install.ws.parent / 'colcon_defaults.yaml'
    defaults.write_text('test:\n  packages-select: [quad_common]\n')
    # QUAD_PACKAGE_TESTS=1: the package tests run, whatever the caller chose (it checks them).
    result = run(['scripts/run_tests.sh', '-k', 'readme or refused'],
                 {**ros_install.env, 'COLCON_DEFAULTS_FILE': str(defaults),
                  'QUAD_PACKAGE_TESTS': '1'}, ros_install.ws)
    output = result.stdout + result.stderr
    assert result.returncode == 0, output[-6000:]
    assert re.search(r'Summary: [1-9]\d* tests, 0 errors, 0 failures', output), output[-6000:]
    assert re.search(r'=+ \d+ passed', output), output[-3000:]
