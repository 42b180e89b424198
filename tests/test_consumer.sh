#!/usr/bin/env bash
# The installed package as a downstream project meets it: `cmake --install` of this build into a temporary
# prefix, examples/consumer configured against it with find_package(pnpbench), built and run; the installed
# headers, binary and (where built) Python module checked too.
#   tests/test_consumer.sh CMAKE BUILD_DIR SOURCE_DIR PYTHON PYTHON_INSTALL_DIR [LINK_FLAGS [CXX]]
# (PYTHON and PYTHON_INSTALL_DIR empty: no module; LINK_FLAGS for the consumer, e.g. a sanitizer runtime; CXX
# the compiler the package was built with.)
set -euo pipefail
cmake_bin=$1 build=$2 src=$3 python=$4 site=$5 link_flags=${6:-} cxx=${7:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
prefix=$tmp/prefix

"$cmake_bin" --install "$build" --prefix "$prefix" >"$tmp/install.log"
for f in include/pnpbench/solvers/solver.h include/pnpbench/synth/generator.h include/pnpbench/experiments/sweep.h \
  include/pnpbench/common/parse.h lib/cmake/pnpbench/pnpbenchConfig.cmake lib/cmake/pnpbench/pnpbenchConfigVersion.cmake \
  bin/pnpbench; do
  [ -e "$prefix/$f" ] || { echo "FAIL: $prefix/$f not installed"; exit 1; }
done
[ -e "$prefix/include/pnpbench/cli" ] && { echo "FAIL: the CLI's private headers were installed"; exit 1; }

"$cmake_bin" -S "$src/examples/consumer" -B "$tmp/consumer" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_EXE_LINKER_FLAGS="$link_flags" ${cxx:+-DCMAKE_CXX_COMPILER="$cxx"} \
  >"$tmp/configure.log" || { cat "$tmp/configure.log"; exit 1; }
"$cmake_bin" --build "$tmp/consumer" -j 2 >"$tmp/build.log" || { cat "$tmp/build.log"; exit 1; }
# The consumer must have found the installed package, not the build tree.
grep -q "pnpbench_DIR:PATH=$prefix/lib/cmake/pnpbench" "$tmp/consumer/CMakeCache.txt" ||
  { echo "FAIL: the consumer did not find pnpbench under $prefix"; grep pnpbench_DIR "$tmp/consumer/CMakeCache.txt"; exit 1; }
"$tmp/consumer/consumer"

"$prefix/bin/pnpbench" list | grep -q "^ransac-epnp$" || { echo "FAIL: the installed pnpbench does not list ransac-epnp"; exit 1; }

# The learned solvers of an installed binary read the installed weights (PREFIX/share/pnpbench/models) before
# the source tree's, and $PNPBENCH_MODELS_DIR alone where it is set.
if "$prefix/bin/pnpbench" list | grep -q "^net-grouped$"; then
  models=$prefix/share/pnpbench/models
  [ -f "$models/net-grouped-point.pnw" ] || { echo "FAIL: $models/net-grouped-point.pnw not installed"; exit 1; }
  "$prefix/bin/pnpbench" generate --config "$src/experiments/noise_sweep.toml" --samples 1 --out "$tmp/p.csv" \
    2>"$tmp/generate.log"
  "$prefix/bin/pnpbench" solve --solver net-grouped --in "$tmp/p.csv" --out "$tmp/e.csv" 2>"$tmp/solve.log" ||
    { echo "FAIL: the installed net-grouped did not solve"; cat "$tmp/solve.log"; exit 1; }
  mkdir "$tmp/no-models"
  out=$(PNPBENCH_MODELS_DIR="$tmp/no-models" "$prefix/bin/pnpbench" solve --solver net-grouped --in "$tmp/p.csv" \
    --out "$tmp/e2.csv" 2>&1) && { echo "FAIL: solved without weights"; exit 1; }
  echo "$out" | grep -qF "looked in $tmp/no-models)" || { echo "FAIL: PNPBENCH_MODELS_DIR not used: $out"; exit 1; }
  # A damaged installed file is the one read (not the source tree's): its error names it.
  echo "not a weight file" >"$models/net-grouped-point.pnw"
  out=$("$prefix/bin/pnpbench" solve --solver net-grouped --in "$tmp/p.csv" --out "$tmp/e3.csv" 2>&1) &&
    { echo "FAIL: the damaged installed weights were not read"; exit 1; }
  echo "$out" | grep -qF "$models/net-grouped-point.pnw" || { echo "FAIL: not the installed weights: $out"; exit 1; }
fi

if [ -n "$site" ]; then
  PYTHONPATH="$prefix/$site" "$python" -c "
import os, sys, pnpbench
assert os.path.realpath(pnpbench.__file__).startswith(os.path.realpath('$prefix')), pnpbench.__file__
assert 'ransac-epnp' in pnpbench.solvers(), pnpbench.solvers()
# Shipped configs by name: the installed ones first (share/pnpbench/experiments), as the error lists them.
try:
    pnpbench.generate('no_such_config')
    raise AssertionError('an unknown config name was accepted')
except RuntimeError as e:
    assert 'no_such_config.toml in $prefix/share/pnpbench/experiments, ' in str(e), str(e)
assert len(pnpbench.generate('noiseless', samples=2)) == 2
print('installed module:', pnpbench.__file__)
"
fi
echo "PASS: installed to $prefix, consumer built and run"
