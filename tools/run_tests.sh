#!/usr/bin/env bash
# The test command behind `make test`: lint, then every unit and integration test,
# in the sourced workspace, with DDS isolated to this machine and a per-run domain.
# Each phase's time is printed as it ends, and the 15 slowest tests of all phases at the end.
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
REPORTS="$(mktemp -d)"
trap 'rm -rf "$REPORTS"' EXIT
t_all=$SECONDS
phase_start=$SECONDS
phase_end() { echo "run_tests: $1 took $((SECONDS - phase_start)) s"; phase_start=$SECONDS; }

echo "run_tests: ruff check"
ruff check .
echo "run_tests: lint-imports (the floors of docs/ARCHITECTURE.md)"
lint-imports --no-cache
phase_end "lint"

status=0
keep() { [ "$1" -eq 5 ] || status=$1; }  # 5: this selection collected no test (e.g. one file named)
# The unit tests (CPU-bound, one process each) run on every core.
echo "run_tests: pytest, unit tests on 2 workers (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"
python -m pytest -m "not integration" -n 2 --junitxml="$REPORTS/unit.xml" "$@" || keep $?
phase_end "unit tests"

# The same unit tests as if on other x86-64 CPUs: numba compiled for a generic x86-64 CPU (and, for
# the model's tests, for an AVX2 one), numpy's SIMD kernels and OpenBLAS's held to the same level. A
# test whose bound holds on one CPU's rounding only fails here on every machine (tools/cpu_profile.sh).
echo "run_tests: pytest, unit tests as on a generic x86-64 CPU, the model's also as on an AVX2 one"
generic_args=(-m "not integration" -p no:cacheprovider --junitxml="$REPORTS/generic.xml")
avx2_args=(-m "not integration" -p no:cacheprovider --junitxml="$REPORTS/avx2.xml" spinner_sim/test)
if [ $# -gt 0 ]; then avx2_args=(-m "not integration" -p no:cacheprovider --junitxml="$REPORTS/avx2.xml"); fi
tools/cpu_profile.sh generic python -m pytest -q "${generic_args[@]}" "$@" > "$REPORTS/generic.log" 2>&1 &
pid_generic=$!
tools/cpu_profile.sh haswell python -m pytest -q "${avx2_args[@]}" "$@" > "$REPORTS/avx2.log" 2>&1 &
pid_avx2=$!
for profile in generic avx2; do
  pid_var="pid_$profile"
  code=0; wait "${!pid_var}" || code=$?
  tail -n 15 "$REPORTS/$profile.log" | sed "s/^/[$profile] /"
  keep $code
done
phase_end "unit tests on the generic and AVX2 profiles"

# The integration tests (each a graph of several node processes over DDS) two at a time, a file per
# worker (module fixtures), except those marked `alone` (a wall-clock bound, or a device such as
# Aravis's fake camera), which run last, one at a time.
echo "run_tests: pytest, integration tests two at a time"
python -m pytest -m "integration and not alone" -n 2 --dist loadfile --junitxml="$REPORTS/integration.xml" "$@" \
  || keep $?
phase_end "integration tests two at a time"
echo "run_tests: pytest, integration tests that run alone"
python -m pytest -m "integration and alone" -p no:xdist --junitxml="$REPORTS/alone.xml" "$@" || keep $?
phase_end "integration tests alone"
python tools/slowest_tests.py 15 "$REPORTS"/*.xml || true
echo "run_tests: tests took $((SECONDS - t_all)) s in all"
[ "$status" -eq 5 ] && status=0
exit "$status"
