#!/usr/bin/env bash
# Fly the mission without ROS: the installed offline_runner of mission_runner (plant +
# guidance + attitude PD + waypoint manager in one process).
#   scripts/fly_offline.sh [--config FILE] [--seed N] [--out DIR]
# --config defaults to the repository's config/paper_mission.yaml; all arguments are passed
# to offline_runner unchanged (`scripts/fly_offline.sh --help` lists them).
set -euo pipefail

root=$(cd -- "$(dirname -- "${BASH_SOURCE[0]}")/.." && pwd -P)
# shellcheck source=scripts/setup_env.sh
source "$root/scripts/setup_env.sh"

runner="$root/install/mission_runner/lib/mission_runner/offline_runner"
if [ ! -x "$runner" ]; then
    echo "fly_offline.sh: $runner is not installed (see log/setup_env_build.log)" >&2
    exit 1
fi
for arg in "$@"; do
    case "$arg" in
        --config | --config=*) exec "$runner" "$@" ;;
    esac
done
exec "$runner" --config "$root/config/paper_mission.yaml" "$@"
