"""flake8 over the workspace's Python code (src/, test/, scripts/*.py), settings in .flake8."""

from pathlib import Path
import subprocess
import sys


def test_flake8(repo_root: Path) -> None:
    targets = ['src', 'test'] + sorted(
        str(path.relative_to(repo_root)) for path in (repo_root / 'scripts').glob('*.py'))
    proc = subprocess.run(
        [sys.executable, '-m', 'flake8', '--config', str(repo_root / '.flake8'), *targets],
        cwd=repo_root, capture_output=True, text=True, check=False)
    findings = proc.stdout.strip()
    print(findings)
    assert proc.returncode == 0 and not findings, (
        f'flake8 found {len(findings.splitlines())} problem(s) (exit {proc.returncode}):\n'
        f'{findings}\n{proc.stderr}')
