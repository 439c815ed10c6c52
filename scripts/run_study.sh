#!/usr/bin/env bash
# Run a study on Dask: the installed `study` of mission_runner (what `ros2 run mission_runner
# study` starts), in this workspace's environment.
#   scripts/run_study.sh config/studies/tau_x_wind_scale.yaml [--scheduler ADDRESS]
#       [--workers N] [--out DIR] [--resume]
# All arguments are passed to study unchanged (`scripts/run_study.sh --help` lists them);
# docs/studies.md describes the study file and the outputs.
set -euo pipefail

root=$(cd -- "$(dirname -- "${BASH_SOURCE[0]}")/.." && pwd -P)
# shellcheck source=scripts/setup_env.sh
source "$root/scripts/setup_env.sh"

runner="$root/install/mission_runner/lib/mission_runner/study"
if [ ! -x "$runner" ]; then
    echo "run_study.sh: $runner is not installed (see log/setup_env_build.log)" >&2
    exit 1
fi
exec "$runner" "$@"
