#!/usr/bin/env bash
# The main job: install what is missing, build, and reproduce the paper's synthetic figures quickly (200
# problems per level instead of 2000): CSV, PNG and SVG under results/quick/paper/, a summary at the end.
# The full run (`build/pnpbench reproduce`) writes the committed results/paper/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
scripts/build.sh
build/pnpbench reproduce --quick
