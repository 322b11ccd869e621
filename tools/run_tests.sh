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
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$((1 + $$ % 70))}"  # 1-70: clear of the runs' own (conftest.py)
export MPLBACKEND=Agg
echo "run_tests: ruff check"
ruff check .
echo "run_tests: lint-imports (the floors of docs/ARCHITECTURE.md)"
lint-imports --no-cache
# The unit tests (CPU-bound, one process each) run on every core; the integration tests (each a
# graph of several node processes over DDS) two at a time, a file per worker (module fixtures), except
# those marked `alone` (a wall-clock bound, or a device such as Aravis's fake camera), which run last,
# one at a time.
echo "run_tests: pytest, unit tests on 2 workers (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"
status=0
python -m pytest -m "not integration" -n 2 "$@" || status=$?
keep() { [ "$1" -eq 5 ] || status=$1; }  # 5: this selection collected no test (e.g. one file named)
echo "run_tests: pytest, integration tests two at a time"
python -m pytest -m "integration and not alone" -n 2 --dist loadfile "$@" || keep $?
echo "run_tests: pytest, integration tests that run alone"
python -m pytest -m "integration and alone" -p no:xdist "$@" || keep $?
[ "$status" -eq 5 ] && status=0
exit "$status"
