#!/usr/bin/env bash
# Builds the unit suite without LibTorch under AddressSanitizer (leaks included) + UndefinedBehaviorSanitizer
# into build-sanitize/ (the build scripts/fuzz.sh shares: scripts/configure_sanitized.sh) and runs it with
# ctest. Any sanitizer report fails it, also one from a child process (test_cli and others run the pnpbench
# binary): reports go to build-sanitize/sanitizer-logs/, and a report there fails the run even where the test
# that caused it passed.
#   scripts/sanitize.sh
#   PNPBENCH_SANITIZE_ALL=1              also the tests left out below
# Configured with warnings as errors and every test of the configuration but those below, it stands in for
# a plain build without LibTorch in .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."

# Left out (PNPBENCH_SANITIZE_ALL=1 runs them): the accuracy bounds, the CTest groups */AccuracyRegression/*
# (test_solvers), Levels/PvnetAccuracy/* (test_pvnet) and Backends/LmBackendAccuracy/* (test_opencv_family:
# 40 problems of ransac-epnp+lm per refinement backend). Each runs one solver on 200 problems for a
# statistic, and under ASan they are slow: ransac-epnp+lm at 5 px / 0.1 took 163 s here, at 15 px / 0.3
# 296 s (its timeout is 300 s); the 29 of them took 585 of the suite's 1425 test-seconds. They add no code
# path: SolverProperties.* runs every registered solver (the +lm ones included) through solve, failure and
# batch on a few problems, and PvnetVoting.* / PvnetUncertainty.* / PvnetDegenerate.* run the PVNet solvers'
# paths. Every one of them still runs in the plain build of scripts/test.sh.
# The `slow` label too (suites named *Slow: TunedRansacSlow tunes on 500 problems a level, 7 minutes in the
# plain build): a statistic over hundreds of solves, no code path the unit cases leave out.
excluded='/(AccuracyRegression|PvnetAccuracy|LmBackendAccuracy)/'
ctest_args=(-E "$excluded" -LE slow)
[ "${PNPBENCH_SANITIZE_ALL:-0}" = 1 ] && ctest_args=()

t0=$(date +%s)
scripts/configure_sanitized.sh
cmake --build build-sanitize -j "$(nproc)"
t1=$(date +%s)
echo "sanitize: built in $((t1 - t0)) s"

logs=$PWD/build-sanitize/sanitizer-logs
rm -rf "$logs"
mkdir -p "$logs"
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:log_path=$logs/asan"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:log_path=$logs/ubsan"
rc=0
ctest --test-dir build-sanitize --output-on-failure -j "$(nproc)" "${ctest_args[@]}" || rc=$?
echo "sanitize: ctest ran in $(($(date +%s) - t1)) s"
if compgen -G "$logs/*" >/dev/null; then
  echo "sanitize: sanitizer reports:" >&2
  for f in "$logs"/*; do
    echo "---- $f" >&2
    head -60 "$f" >&2
  done
  exit 1
fi
exit "$rc"
