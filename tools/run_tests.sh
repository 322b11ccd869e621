#!/usr/bin/env bash
# The test command behind `make test`: lint, then every unit and integration test,
# in the sourced workspace, with DDS isolated to this machine and a per-run domain.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
set +u
# shellcheck disable=SC1091
source ros2_ws/install/setup.bash
set -u
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$((1 + $$ % 100))}"
export MPLBACKEND=Agg
echo "run_tests: ruff check"
ruff check .
echo "run_tests: lint-imports (the floors of docs/ARCHITECTURE.md)"
lint-imports --no-cache
echo "run_tests: pytest (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"
python -m pytest "$@"
