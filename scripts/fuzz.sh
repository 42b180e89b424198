#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ (clang, AddressSanitizer + UndefinedBehaviorSanitizer) into
# build-sanitize/ (the build scripts/sanitize.sh shares) and runs each for a bounded time from its committed
# seed corpus (fuzz/corpus/TARGET/, never written: new inputs go to build-sanitize/fuzz-corpus/TARGET/). Prints
# per target its run time and executions; exits non-zero on any finding (a crash, a sanitizer report, a leak,
# an input slower than the timeout, memory past the limit, an exception the reader does not document, a
# failed round trip), keeping the input that found it in build-sanitize/fuzz-findings/.
#   scripts/fuzz.sh [TARGET...]          all targets by default
#   PNPBENCH_FUZZ_SECONDS=N              seconds per target (default 60)
#   PNPBENCH_FUZZ_JOBS=N                 targets run at once (default: the number of cores)
#   PNPBENCH_FUZZ_SEED=N                 libFuzzer's random seed (default 0: a new one each run)
#   PNPBENCH_FUZZ_RUNS=N                 stop each target after N inputs (default: no limit, time only); with a
#                                        fixed seed the inputs tried are then the same on every machine
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${PNPBENCH_FUZZ_SECONDS:-60}
jobs=${PNPBENCH_FUZZ_JOBS:-$(nproc)}
seed=${PNPBENCH_FUZZ_SEED:-0}
runs=${PNPBENCH_FUZZ_RUNS:--1}
all=(fuzz_problems_csv fuzz_sweep_toml fuzz_train_toml fuzz_net_file fuzz_checkpoint fuzz_parts fuzz_summary_csv
     fuzz_estimates_csv)
targets=("$@")
[ $# -gt 0 ] || targets=("${all[@]}")

# The instrumented build that scripts/sanitize.sh shares (scripts/configure_sanitized.sh says how).
t0=$(date +%s)
scripts/configure_sanitized.sh
cmake --build build-sanitize -j "$(nproc)" --target "${targets[@]}"
echo "fuzz: built ${#targets[@]} targets in $(($(date +%s) - t0)) s"

mkdir -p build-sanitize/fuzz-findings build-sanitize/fuzz-logs
# A smaller quarantine than ASan's 256 MB: about 1.2 times the executions per second here, and a freed block
# still waits 64 MB of allocations before it is reused.
export ASAN_OPTIONS=${ASAN_OPTIONS:-quarantine_size_mb=64}
run_one() {
  local t=$1 dict=()
  rm -rf "build-sanitize/fuzz-corpus/$t"
  mkdir -p "build-sanitize/fuzz-corpus/$t"
  [ -f "fuzz/dict/$t.dict" ] && dict=(-dict="fuzz/dict/$t.dict")
  local start rc=0
  start=$EPOCHREALTIME
  "build-sanitize/$t" -max_total_time="$seconds" -runs="$runs" -seed="$seed" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="build-sanitize/fuzz-findings/$t-" "${dict[@]}" "build-sanitize/fuzz-corpus/$t" "fuzz/corpus/$t" \
    >"build-sanitize/fuzz-logs/$t.log" 2>&1 || rc=$?
  echo "$rc $(awk -v a="$start" -v b="$EPOCHREALTIME" 'BEGIN { print b - a }')" >"build-sanitize/fuzz-logs/$t.status"
}

running=0
for t in "${targets[@]}"; do
  [ -d "fuzz/corpus/$t" ] || { echo "fuzz: no seed corpus fuzz/corpus/$t" >&2; exit 2; }
  run_one "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then
    wait -n
    running=$((running - 1))
  fi
done
wait

failed=0
printf '%-20s %8s %14s  %s\n' target seconds executions result
for t in "${targets[@]}"; do
  read -r rc secs <"build-sanitize/fuzz-logs/$t.status"
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "build-sanitize/fuzz-logs/$t.log" | tail -1)
  result=ok
  if [ "$rc" != 0 ]; then
    result="FINDING (exit $rc): build-sanitize/fuzz-logs/$t.log"
    failed=1
  fi
  printf '%-20s %8.1f %14s  %s\n' "$t" "$secs" "${execs:-?}" "$result"
done
if [ "$failed" != 0 ]; then
  for t in "${targets[@]}"; do
    read -r rc _ <"build-sanitize/fuzz-logs/$t.status"
    [ "$rc" = 0 ] && continue
    echo "---- $t (last lines of build-sanitize/fuzz-logs/$t.log)" >&2
    grep -E "ERROR|SUMMARY|fuzz property|Test unit written|==[0-9]+==|#[0-9]+ 0x" "build-sanitize/fuzz-logs/$t.log" |
      head -25 >&2 || true
  done
  echo "fuzz: findings above; reproduce one with build-sanitize/TARGET build-sanitize/fuzz-findings/FILE" >&2
  exit 1
fi
echo "fuzz: no findings"
