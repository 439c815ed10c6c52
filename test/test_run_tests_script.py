"""scripts/run_tests.sh fails, with one line naming the cause, when pytest collects no test."""

from __future__ import annotations

import subprocess

from support.environment import caller_environment


def test_a_selection_that_matches_no_test_fails(repo_root):
    # QUAD_PACKAGE_TESTS=0: only the system-test step runs (not a whole colcon test in a test)
    env = {**caller_environment(), 'QUAD_PACKAGE_TESTS': '0'}
    result = subprocess.run(
        [str(repo_root / 'scripts/run_tests.sh'), '-k', 'no_test_is_named_like_this', '-q',
         '-p', 'no:cacheprovider'],
        capture_output=True, text=True, env=env, cwd=repo_root, timeout=300)
    assert result.returncode == 5, result.stdout + result.stderr
    assert ('run_tests.sh: pytest collected no test in test/ (exit 5): check the arguments: '
            '-k no_test_is_named_like_this' in result.stderr), result.stderr
