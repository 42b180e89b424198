#!/usr/bin/env bash
# Installs what is missing, builds with warnings as errors, and runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
scripts/build.sh -DPNPBENCH_WERROR=ON
ctest --test-dir build --output-on-failure -j "$(nproc)"
