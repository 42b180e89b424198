#!/usr/bin/env bash
# Configures and builds pnpbench into build/ (Release). Extra arguments go to cmake, e.g. -DPNPBENCH_WERROR=ON.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build build -j "$(nproc)"
