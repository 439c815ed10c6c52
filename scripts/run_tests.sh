#!/usr/bin/env bash
# Every test of the workspace: the package tests (src/*/test, through `colcon test`), then the
# system tests (test/, plain pytest) last, so the output ends with pytest's summary line.
#   scripts/run_tests.sh [PYTEST_ARGS...]   e.g. scripts/run_tests.sh -k offline -x
# Extra arguments go to the final pytest only. Exit status: non-zero if anything failed, and
# pytest's 5 when the final pytest collected no test (e.g. a -k that matches nothing).
# QUAD_PACKAGE_TESTS=0 skips the package tests (only the system tests run).
# The run gets its own ROS_DOMAIN_ID (from its PID) and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST;
# test/conftest.py's ros_env fixture gives each subprocess-starting test a domain of its own.
set -uo pipefail

root=$(cd -- "$(dirname -- "${BASH_SOURCE[0]}")/.." && pwd -P)
# shellcheck source=scripts/setup_env.sh
source "$root/scripts/setup_env.sh" || exit 1

export ROS_DOMAIN_ID=$(($$ % 101 + 1))
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
cd "$root" || exit 1

failed=0
if [ "${QUAD_PACKAGE_TESTS:-1}" != 0 ]; then
    python -m colcon test --base-paths src --return-code-on-test-failure \
        --event-handlers console_cohesion+ status- desktop_notification- terminal_title- ||
        failed=1
    python -m colcon test-result --test-result-base build --verbose || failed=1
fi

python -m pytest test/ "$@"
rc=$?
if [ "$rc" -eq 5 ]; then
    echo "run_tests.sh: pytest collected no test in test/ (exit 5): check the arguments: $*" >&2
fi
if [ "$rc" -ne 0 ]; then
    exit "$rc"
fi
exit "$failed"
