#!/usr/bin/env bash
# Configures build-sanitize/: the one instrumented build that scripts/sanitize.sh (the unit suite) and
# scripts/fuzz.sh (the libFuzzer targets) share, so that CI compiles the libraries once for both.
#   scripts/configure_sanitized.sh
# clang (libFuzzer needs it), -O1 with line tables (usable stacks at a fraction of -g's compile time),
# assertions on (no NDEBUG: Eigen's and the standard library's checks are findings too), AddressSanitizer
# (leaks included) + UndefinedBehaviorSanitizer + libFuzzer's coverage (PNPBENCH_FUZZ), without LibTorch,
# warnings as errors. -Wno-pass-failed: clang at -O1 cannot vectorise an `omp simd` loop and says so; that
# is a note about speed in a build made for checks, not a defect.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build-sanitize -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" -DCMAKE_CXX_FLAGS="-Wno-pass-failed" \
  -DPNPBENCH_FUZZ=ON -DPNPBENCH_WITH_TORCH=OFF -DPNPBENCH_BUILD_TESTS=ON -DPNPBENCH_BUILD_BENCH=OFF \
  -DPNPBENCH_WERROR=ON >/dev/null
