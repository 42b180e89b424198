#!/usr/bin/env bash
# A sharded sweep on a real single-node Slurm cluster: starts munged, slurmctld and slurmd from Debian's
# packages (slurm-wlm, munge) with a minimal slurm.conf in a temporary directory, submits a 3-shard sweep
# through scripts/slurm/submit.sh (sbatch --array, then a merge job with --dependency=afterok), waits, and
# checks that the merged summary equals the unsharded run in every column but the timing (ms_per_solve,
# ms_median). Stops every
# daemon it started and removes its directory, also on failure.
#   tests/slurm/test_slurm.sh PNPBENCH_EXE SOURCE_DIR
# Exit 0: passed; 1: failed; 77: skipped (Slurm or munge not installed).
set -euo pipefail
exe=$(realpath "$1")
src=$(realpath "$2")
for tool in munged slurmctld slurmd sbatch scontrol sinfo; do
  if ! command -v "$tool" > /dev/null; then
    echo "SKIPPED: $tool not found (apt-get install slurm-wlm munge; scripts/install_deps.sh does)"
    exit 77
  fi
done
t0=$(date +%s)
work=$(mktemp -d /tmp/pnpbench-slurm.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2> /dev/null || true; done
  if [ "${keep:-0}" = 1 ]; then echo "kept $work"; else rm -rf "$work"; fi
}
trap cleanup EXIT
fail() {
  echo "FAILED: $*"
  for f in "$work"/*.log "$work"/out/*.out; do
    [ -f "$f" ] && { echo "--- $f"; tail -n 20 "$f"; }
  done
  exit 1
}

# munge: its own key and socket.
head -c 1024 /dev/urandom > "$work/munge.key"
chmod 400 "$work/munge.key"
munged --force --socket="$work/munge.socket" --key-file="$work/munge.key" --pid-file="$work/munged.pid" \
  --log-file="$work/munged.log" --seed-file="$work/munged.seed" || fail "munged did not start"
pids+=("$(cat "$work/munged.pid")")

# Free ports for the controller and the node daemon.
port() { /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
ctld_port=$(port)
slurmd_port=$(port)
node=$(hostname -s)
mkdir -p "$work/state" "$work/spool" "$work/out"
cat > "$work/slurm.conf" << CONF
ClusterName=pnpbench-test
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge.socket
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
slurmctld -D -i -f "$SLURM_CONF" > "$work/slurmctld.stdout.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$node" > "$work/slurmd.stdout.log" 2>&1 &
pids+=($!)
for _ in $(seq 1 60); do
  state=$(sinfo -h -N -o '%t' 2> /dev/null || true)
  case "$state" in idle*) break ;; esac
  sleep 1
done
case "$state" in idle*) ;; *) fail "the node is not idle after 60 s (state '$state')" ;; esac
echo "slurm: controller and node up ($(sinfo -h -o '%P %D %t'))"

# The sweep: a few levels, fast solvers, enough problems that every shard has work at every level.
cat > "$work/sweep.toml" << 'TOML'
name = "slurm_test"
samples = 30
seed = 7
solvers = ["epnp-all", "ransac-epnp"]

[sweep]
variable = "noise_px"
values = [0, 4, 12]
outlier_ratio = 0.1
TOML
"$exe" sweep --config "$work/sweep.toml" --threads 1 --quiet --out "$work/unsharded.csv" ||
  fail "the unsharded sweep failed"

export PNPBENCH=$exe
(cd "$work" && "$src/scripts/slurm/submit.sh" "$work/sweep.toml" 3 "$work/out" "$work/merged.csv") ||
  fail "submit.sh failed"
for _ in $(seq 1 300); do
  [ -z "$(squeue -h -o '%i' 2> /dev/null)" ] && break
  sleep 1
done
[ -z "$(squeue -h -o '%i')" ] || fail "jobs still queued after 300 s: $(squeue -h)"
[ -s "$work/merged.csv" ] || fail "the merge job wrote no $work/merged.csv"

# Every column but the timing must be equal.
strip() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "ms_per_solve" || $i == "ms_median") skip[i] = 1 }
           !/^#/ { line = ""; for (i = 1; i <= NF; i++) if (!(i in skip)) line = line (i > 1 ? "," : "") $i; print line }' "$1"
}
if ! diff <(strip "$work/unsharded.csv") <(strip "$work/merged.csv") > "$work/diff.txt"; then
  cat "$work/diff.txt"
  fail "the merged summary differs from the unsharded run"
fi
rows=$(($(grep -vc '^#' "$work/merged.csv") - 1))
[ "$rows" -eq 6 ] || fail "expected 6 summary rows (2 solvers x 3 levels), got $rows"
echo "PASSED: 3 array tasks and a dependent merge on Slurm $(sinfo -V | cut -d' ' -f2) equal the unsharded run ($rows rows, all columns but ms_per_solve), $(($(date +%s) - t0)) s"
