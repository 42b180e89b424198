#!/usr/bin/env bash
# The installed package as a downstream project meets it: `cmake --install` of this build into a temporary
# prefix, examples/consumer configured against it with find_package(pnpbench), built and run; every installed
# header compiled alone against the exported target; examples/plugin built against it, in two versions, and
# swept with by the installed binary (listed, three shards merged into the unsharded CSV, parts of the two
# versions refused by merge); the installed binary and (where built) Python module checked too.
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

# `list` is captured first: under pipefail, `pnpbench list | grep -q` fails when grep stops reading early and the
# writer dies of SIGPIPE, which a longer solver list makes likely.
installed_list=$("$prefix/bin/pnpbench" list)
grep -q "^ransac-epnp$" <<<"$installed_list" || { echo "FAIL: the installed pnpbench does not list ransac-epnp"; exit 1; }

# Every installed header compiles on its own in a project that only finds the package and links its target:
# one translation unit per header, the list generated from the prefix so that a new header is covered.
headers=$tmp/headers
mkdir -p "$headers/src"
n_headers=0
while IFS= read -r h; do
  rel=${h#"$prefix/include/pnpbench/"}
  printf '#include "%s"\n' "$rel" >"$headers/src/$(echo "$rel" | tr '/.' '__').cc"
  n_headers=$((n_headers + 1))
done < <(find "$prefix/include/pnpbench" -name '*.h' | sort)
[ "$n_headers" -ge 30 ] || { echo "FAIL: only $n_headers headers installed"; exit 1; }
cat >"$headers/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.18)
project(pnpbench_headers LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(pnpbench REQUIRED)
file(GLOB sources ${CMAKE_SOURCE_DIR}/src/*.cc)
add_library(headers OBJECT ${sources})
target_link_libraries(headers PRIVATE pnpbench::pnpbench)
CMAKE
"$cmake_bin" -S "$headers" -B "$headers/build" -DCMAKE_PREFIX_PATH="$prefix" ${cxx:+-DCMAKE_CXX_COMPILER="$cxx"} \
  >"$tmp/headers_configure.log" || { cat "$tmp/headers_configure.log"; exit 1; }
"$cmake_bin" --build "$headers/build" -j 2 >"$tmp/headers_build.log" 2>&1 ||
  { grep -B2 -A6 "error" "$tmp/headers_build.log" | head -60; echo "FAIL: an installed header does not compile alone"; exit 1; }
echo "$n_headers installed headers compile alone"

# examples/plugin against the installed package, in two versions (another version string, so another file).
for v in 1.0 1.1; do
  "$cmake_bin" -S "$src/examples/plugin" -B "$tmp/plugin-$v" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" \
    -DRANSAC_SQPNP_VERSION="$v" -DCMAKE_MODULE_LINKER_FLAGS="$link_flags" ${cxx:+-DCMAKE_CXX_COMPILER="$cxx"} \
    >"$tmp/plugin_configure.log" || { cat "$tmp/plugin_configure.log"; exit 1; }
  "$cmake_bin" --build "$tmp/plugin-$v" -j 2 >"$tmp/plugin_build.log" 2>&1 || { cat "$tmp/plugin_build.log"; exit 1; }
done
plugin=$tmp/plugin-1.0/libransac_sqpnp.so plugin2=$tmp/plugin-1.1/libransac_sqpnp.so
pnpbench=$prefix/bin/pnpbench
grep -q "^example-sqpnp$" <<<"$installed_list" && { echo "FAIL: example-sqpnp listed without the plugin"; exit 1; }
listed=$("$pnpbench" --plugin "$plugin" list)
echo "$listed" | grep -q "^example-sqpnp$" || { echo "FAIL: the plugin's solver is not listed: $listed"; exit 1; }
echo "$listed" | grep -qF "    from plugin $plugin (version example-sqpnp 1.0)" ||
  { echo "FAIL: list does not name the plugin: $listed"; exit 1; }
# A robust estimator of a plugin declares its budget as the built-in ones do.
echo "$listed" | grep -A4 "^example-sqpnp$" | grep -qF "    budget defaults: max_iterations=100;confidence=0.99;threshold_px=8" ||
  { echo "FAIL: list gives no budget of the plugin's solver: $listed"; exit 1; }
cat >"$tmp/plugged.toml" <<'TOML'
name = "plugged"
seed = 5
samples = 12
solvers = ["example-sqpnp", "ransac-epnp", "example-sqpnp+lm"]
[sweep]
variable = "outlier_ratio"
values = [0.0, 0.3]
noise_px = 2
[solver_options."example-sqpnp"]
iterations = 200
TOML
sweep() { "$pnpbench" --plugin "$1" sweep --quiet --config "$tmp/plugged.toml" "${@:2}"; }
sweep "$plugin" --out "$tmp/whole.csv"
for k in 1 2 3; do sweep "$plugin" --shard $k/3 --out "$tmp/part$k.csv" 2>/dev/null; done
"$pnpbench" merge --out "$tmp/merged.csv" "$tmp"/part{1,2,3}.csv 2>/dev/null
# ms_per_solve and ms_median (found by the header) are the columns that may differ between runs.
untimed() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "ms_per_solve" || $i == "ms_median") skip[i] = 1 }
           { line = ""; for (i = 1; i <= NF; i++) if (!(i in skip)) line = line (i > 1 ? "," : "") $i; print line }' "$1"
}
diff <(untimed "$tmp/whole.csv") <(untimed "$tmp/merged.csv") ||
  { echo "FAIL: the merged shards differ from the unsharded sweep"; exit 1; }
# Its numbers are a solver's: two levels each of it and its +lm, and at 2 px every problem solved with err3d
# under 1 % of the diameter.
[ "$(grep -c '^example-sqpnp' "$tmp/whole.csv")" = 4 ] || { echo "FAIL: rows of example-sqpnp"; cat "$tmp/whole.csv"; exit 1; }
awk -F, '$1 == "example-sqpnp" && ($7 != 0 || $9 > 0.01) { bad = 1 } END { exit bad }' "$tmp/whole.csv" ||
  { echo "FAIL: example-sqpnp's numbers"; cat "$tmp/whole.csv"; exit 1; }
# Another build of the plugin is another sweep: merge refuses to mix their parts.
sweep "$plugin2" --shard 3/3 --out "$tmp/part3-v2.csv" 2>/dev/null
[ "$(grep '^# fingerprint' "$tmp/part3.csv")" != "$(grep '^# fingerprint' "$tmp/part3-v2.csv")" ] ||
  { echo "FAIL: the plugin's version does not enter the fingerprint"; exit 1; }
out=$("$pnpbench" merge --out "$tmp/mixed.csv" "$tmp"/part{1,2}.csv "$tmp/part3-v2.csv" 2>&1) &&
  { echo "FAIL: merge mixed two builds of the plugin"; exit 1; }
echo "$out" | grep -qF "solver 'example-sqpnp' is of another build here" || { echo "FAIL: merge said: $out"; exit 1; }
echo "plugin: listed, swept, sharded and merged; two builds refused"

# The learned solvers of an installed binary read the installed weights (PREFIX/share/pnpbench/models) before
# the source tree's, and $PNPBENCH_MODELS_DIR alone where it is set.
if grep -q "^net-grouped$" <<<"$installed_list"; then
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
