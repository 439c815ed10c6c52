#!/usr/bin/env bash
# Every test of the workspace: the package tests (src/*/test, through `colcon test`), then the
# system tests (test/, plain pytest) last, so the output ends with pytest's summary line.
#   scripts/run_tests.sh [PYTEST_ARGS...]   e.g. scripts/run_tests.sh -k offline -x
# Extra arguments go to the final pytest only. Exit status: non-zero if anything failed.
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
python -m colcon test --base-paths src --return-code-on-test-failure \
    --event-handlers console_cohesion+ status- desktop_notification- terminal_title- ||
    failed=1
summary=$(python -m colcon test-result --test-result-base build --verbose) || failed=1
printf '%s\n' "$summary"
# "Summary: N tests, N errors, N failures, N skipped"
package_tests=$(sed -n 's/^Summary: \([0-9][0-9]*\) tests.*/\1/p' <<<"$summary" | tail -n 1)

python -m pytest test/ "$@"
rc=$?
# pytest's 5 is "no tests collected": not a failure when the package tests ran some.
if [ "$rc" -eq 5 ] && [ "${package_tests:-0}" -gt 0 ]; then
    rc=0
fi
if [ "$rc" -ne 0 ]; then
    exit "$rc"
fi
exit "$failed"
