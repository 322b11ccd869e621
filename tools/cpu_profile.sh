#!/usr/bin/env bash
# Run a command as if on another x86-64 CPU: numba compiles for that CPU, numpy's runtime-dispatched
# SIMD kernels and OpenBLAS's are held to what that CPU has. The host's own rounding is not the only
# one a test may rely on (tools/run_tests.sh runs the unit tests this way).
#
#   tools/cpu_profile.sh generic|haswell COMMAND ...
#     generic  x86-64 baseline: numba "generic", numpy at its baseline (SSE4.2), OpenBLAS Nehalem kernels
#     haswell  AVX2 + FMA, no AVX-512 (Intel Haswell..Alder Lake, AMD Zen 1-3): numba "haswell",
#              numpy without its AVX-512 kernels, OpenBLAS Haswell kernels
set -euo pipefail
profile="${1:?usage: cpu_profile.sh generic|haswell COMMAND ...}"
shift
case "$profile" in
  generic) export NUMBA_CPU_NAME=generic NPY_DISABLE_CPU_FEATURES="X86_V3 X86_V4 AVX512_ICL AVX512_SPR" \
             OPENBLAS_CORETYPE=Nehalem ;;
  haswell) export NUMBA_CPU_NAME=haswell NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SPR" \
             OPENBLAS_CORETYPE=Haswell ;;
  *) echo "cpu_profile.sh: unknown profile '$profile' (generic, haswell)" >&2; exit 2 ;;
esac
export SPINNER_CPU_PROFILE="$profile"
exec "$@"
