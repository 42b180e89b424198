#!/bin/bash
# The hostile cases of issues 28 and 38 ("Hostile input", rounds two and three), run as a user would run them
# against a build:
# each refusal must be one clear line on stderr with a non-zero status that is not a signal's, within 60 s, with
# no input file changed, no file left behind and at most 2 GiB resident; each interrupted run must exit with
# the signal's conventional status (130, 143) and leave no file; pnpbench.sweep must raise KeyboardInterrupt
# within a second of Ctrl-C. The unit suite holds a test per case (tests/test_cli.cc, test_python.py, ...);
# this is the same list end to end, for a fresh clone. Usage: scripts/hostile.sh [BUILD_DIR] (default build).
set -u
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=$(cd "${1:-$ROOT/build}" && pwd)
P=$BUILD/pnpbench
PY=/usr/bin/python3
export PYTHONPATH=$BUILD/python OMP_NUM_THREADS=1
[ -x "$P" ] || { echo "hostile.sh: no $P (build first: scripts/build.sh)" >&2; exit 2; }
W=$(mktemp -d)   # the user's folder: every case's inputs, and nothing else
M=$(mktemp -d)   # this script's own files
trap 'rm -rf "$W" "$M"' EXIT
cd "$W"
count=0
failed=0

# Every file of the user's folder and its digest, and every link and where it leads (a dangling one too), but
# those matching $busy: a run of the case's own at work.
busy=
snapshot() {
  find . -type f ! -name "${busy:-/}" -print0 | sort -z | xargs -0 -r sha256sum
  find . -type l ! -name "${busy:-/}" -printf 'link %p -> %l\n' | sort
}

bad() {
  echo "FAIL  $1: $2"
  sed 's/^/      | /' "$M/err" | head -5
  failed=$((failed + 1))
}

# Run "$@" and judge it as a refusal whose one stderr line holds NEEDLE.
refused() {
  local name=$1 needle=$2
  shift 2
  count=$((count + 1))
  snapshot > "$M/before"
  /usr/bin/time -f %M -o "$M/rss" timeout 60 "$@" > "$M/out" 2> "$M/err"
  local rc=$? rss
  rss=$(tail -1 "$M/rss" 2> /dev/null || echo 0)
  snapshot > "$M/after"
  if [ $rc -eq 124 ]; then bad "$name" "no answer within 60 s"
  elif [ $rc -eq 0 ]; then bad "$name" "exit 0: not refused"
  elif [ $rc -ge 128 ]; then bad "$name" "killed by signal $((rc - 128))"
  elif [ "$(grep -c . "$M/err")" -ne 1 ]; then bad "$name" "$(grep -c . "$M/err") lines on stderr, not one"
  elif ! grep -qF -- "$needle" "$M/err"; then bad "$name" "the message lacks '$needle'"
  elif ! cmp -s "$M/before" "$M/after"; then bad "$name" "a file changed, appeared or vanished: $(diff "$M/before" "$M/after" | grep '^[<>]' | head -3 | tr '\n' ' ')"
  elif [ "${rss:-0}" -gt 2097152 ]; then bad "$name" "$((rss / 1024)) MiB resident"
  else echo "ok    $name: $(head -c 160 "$M/err")"
  fi
}

# Run "$@" and expect exit 0 (a case that pnpbench used to refuse or mishandle).
works() {
  local name=$1
  shift
  count=$((count + 1))
  if timeout 60 "$@" > "$M/out" 2> "$M/err"; then echo "ok    $name"
  else bad "$name" "exit $? where it should work"
  fi
}

# Start "$@", send SIGNAL after DELAY seconds, expect status 128 + the signal's number and no new file.
interrupted() {
  local name=$1 sig=$2 delay=$3 want
  shift 3
  count=$((count + 1))
  want=$((128 + $(kill -l "$sig")))
  snapshot > "$M/before"
  "$@" > "$M/out" 2> "$M/err" &
  local pid=$!
  sleep "$delay"
  kill -s "$sig" $pid
  wait $pid
  local rc=$?
  snapshot > "$M/after"
  if [ $rc -ne $want ]; then bad "$name" "exit $rc after SIG$sig, not $want"
  elif ! cmp -s "$M/before" "$M/after"; then bad "$name" "files left: $(diff "$M/before" "$M/after" | grep '^>' | head -3 | tr '\n' ' ')"
  else echo "ok    $name: exit $rc, nothing left"
  fi
}

# Python: run CODE, print an exception as one line "Type: message" and exit 1 (a crash keeps its signal).
cat > "$M/run.py" << 'EOF'
import sys
import pnpbench
import numpy as np
try:
    exec(sys.argv[1])
except Exception as e:
    print(type(e).__name__ + ": " + str(e).replace("\n", " "), file=sys.stderr)
    sys.exit(1)
EOF
printf '#!/bin/sh\nexec %s %s "$@"\n' "$PY" "$M/run.py" > "$M/py"
chmod +x "$M/py"
py=$M/py

cat > tiny.toml << 'EOF'
name = "tiny"
preset = "paper"
samples = 3
seed = 1
solvers = ["epnp-all"]
[sweep]
variable = "noise_px"
values = [0, 5]
outlier_ratio = 0.1
EOF
"$P" generate --config tiny.toml --out problems.csv > /dev/null 2>&1
"$P" solve --solver epnp-all --in problems.csv --out estimates.csv > /dev/null 2>&1
"$P" score --problems problems.csv --estimates estimates.csv --out summary.csv > /dev/null 2>&1
ln -s problems.csv link.csv

echo "== data lost"
refused "score --out naming its --estimates" "would destroy the input" \
  "$P" score --problems problems.csv --estimates estimates.csv --out ./estimates.csv
refused "score --out naming its --problems through a link" "would destroy the input" \
  "$P" score --problems problems.csv --estimates estimates.csv --out link.csv
refused "sweep --out naming its own config" "would destroy the input" "$P" sweep --config tiny.toml --out tiny.toml
cp "$ROOT/results/models/net-grouped-point.pnw" w.pnw
sed 's/"epnp-all"\]/"epnp-all", "net-grouped"]\n[solver_options.net-grouped]\nweights = "w.pnw"/' tiny.toml > net.toml
refused "sweep --out naming the weights a solver option names" "would destroy the input" \
  "$P" sweep --config net.toml --out w.pnw

sed -e 's/^samples = .*/samples = 64/' -e 's/^checkpoint_every = .*/checkpoint_every = 1/' \
  -e 's/^log_every = .*/log_every = 1/' -e 's/^val_samples = .*/val_samples = 8/' \
  -e 's/^batch_size = .*/batch_size = 8/' -e 's/^curve_start = .*/curve_start = 0/' \
  -e 's/^cluster_size = .*/cluster_size = 16/' \
  -e 's|^out = .*|out = "t.pnw"|' -e 's|^log = .*|log = "t.log.csv"|' -e 's|^checkpoint = .*|checkpoint = "t.ckpt"|' \
  "$ROOT/tests/data/train_records/train_grouped_point.toml" > train.toml
"$P" train --config train.toml --stop-after 2 --quiet > /dev/null 2>&1
[ -f t.ckpt ] && [ -f t.log.csv ] || echo "FAIL  setup: the tiny training wrote no checkpoint"
refused "train without --resume over a checkpoint" "--overwrite" "$P" train --config train.toml --quiet
sed 's/^cluster_size = .*/cluster_size = 4000/' train.toml > nosample.toml
refused "train --overwrite whose first sample cannot be drawn keeps the log" "no pose with at least 4000 mask cells" \
  "$P" train --config nosample.toml --overwrite --quiet
sed -e 's/^samples = .*/samples = 100000000/' train.toml > long.toml
"$P" train --config long.toml --resume --quiet > "$M/holder.err" 2>&1 &
holder=$!
for _ in $(seq 50); do [ -f t.ckpt.lock ] && break; sleep 0.2; done
lockfile=t.ckpt.lock
busy='t.*'  # the holder writes its checkpoint and log meanwhile
refused "a second train on a checkpoint in use" "in use by process $holder" "$P" train --config long.toml --resume --quiet
sed 's|^checkpoint = .*|checkpoint = "other.ckpt"|' long.toml > otherckpt.toml
refused "a second train of another checkpoint on the log in use" "the log t.log.csv is in use by process $holder" \
  "$P" train --config otherckpt.toml --quiet
busy=
kill -TERM $holder
wait $holder
holder_rc=$?
count=$((count + 1))
if [ $holder_rc -eq 143 ] && [ -n "$lockfile" ] && [ ! -e "$lockfile" ]; then echo "ok    SIGTERM to train: exit 143, its lock removed"
else bad "SIGTERM to train" "exit $holder_rc, lock '${lockfile:-none}' $( [ -e "${lockfile:-/nonexistent}" ] && echo left || echo gone)"
fi
sed -e "s/^samples = .*/samples = 100000/" tiny.toml > big.toml
interrupted "SIGINT during generate" INT 1.5 "$P" generate --config big.toml --out big.csv
interrupted "SIGTERM during generate" TERM 1.5 "$P" generate --config big.toml --out big.csv
interrupted "SIGINT during sweep --errors" INT 1.5 "$P" sweep --config big.toml --quiet --out s.csv --errors e.csv
interrupted "SIGTERM during a sharded sweep" TERM 1.5 "$P" sweep --config big.toml --quiet --shard 1/2 --out s.part.csv

echo "== two outputs, one file"
rm -f two.csv
refused "sweep --out and --errors the same new file" "one output would replace the other" \
  "$P" sweep --config tiny.toml --quiet --out two.csv --errors two.csv
ln -s two.csv two_link.csv
refused "sweep --errors a dangling link to --out" "is the file --out" \
  "$P" sweep --config tiny.toml --quiet --out two.csv --errors two_link.csv
refused "sweep --errors a link to the existing --out" "is the file --out" \
  "$P" sweep --config tiny.toml --quiet --out summary.csv --errors "$W/./summary.csv"
"$P" sweep --config tiny.toml --shard 1/1 --quiet --out whole.part.csv > /dev/null 2>&1
refused "merge --out and --errors one file" "one output would replace the other" \
  "$P" merge --out two.csv --errors ./two.csv whole.part.csv
rm -f two_link.csv

echo "== plugins that break when used"
H=$BUILD/tests/libtest_plugin_hostile.so
if [ -f "$H" ]; then
  for s in hostile-throws-int hostile-null hostile-throws-int+lm hostile-null+lm; do
    refused "plugin: solve with $s" "solver '${s%+lm}'" "$P" --plugin "$H" solve --solver "$s" --in problems.csv --out e.csv
  done
  for s in hostile-throws-int hostile-null+lm hostile-make-int hostile-digest-throws hostile-digest-int hostile-digest-bad+lm; do
    sed "s/^solvers = .*/solvers = [\"$s\"]/" tiny.toml > plug.toml
    refused "plugin: sweep with $s" "(version test-plugin hostile): solver '${s%+lm}'" \
      "$P" --plugin "$H" sweep --config plug.toml --quiet --out s.csv
  done
  works "plugin: list with the hostile plugin" "$P" --plugin "$H" list
else
  count=$((count + 1)); echo "FAIL  plugins: no $H (build the test_plugin target)"; failed=$((failed + 1))
fi

echo "== round two's leftovers"
"$P" sweep --config tiny.toml --shard 1/2147483647 --quiet --out huge.part.csv > /dev/null 2>&1
refused "merge of a part of shard 1/2147483647" "(2147483646 shards in all) of 2147483647" \
  "$P" merge --out merged.csv huge.part.csv
awk -F, 'BEGIN{OFS=","} NR==2{$9="inf"} {print}' summary.csv > infmean.csv
refused "compare: an infinite err3d_mean in the baseline" "column 'err3d_mean' is inf for solver 'epnp-all'" \
  "$P" compare infmean.csv summary.csv

echo "== bad values said"
printf '\xef\xbb\xbf' | cat - problems.csv > bom.csv
works "a problems file with a byte-order mark" "$P" solve --solver epnp-all --in bom.csv --out bom_e.csv
printf '\xef\xbb\xbf' | cat - tiny.toml > bom.toml
works "a config with a byte-order mark" "$P" sweep --config bom.toml --quiet --out bom_s.csv
rm -f bom_e.csv bom_s.csv
mkdir -p one
cp tiny.toml one/
refused "reproduce --exclude of a name no config has" "--exclude 'nope'" \
  "$P" reproduce --configs one --no-plots --out-dir out --exclude nope
refused "reproduce --out-dir ''" "an empty value" "$P" reproduce --configs one --no-plots --out-dir ''
refused "sweep --out ''" "an empty value" "$P" sweep --config tiny.toml --out ''
refused "an option given twice" "--threads given 2 times" "$P" sweep --config tiny.toml --threads 1 --threads 2
refused "a flag given twice" "--quiet given 2 times" "$P" sweep --config tiny.toml --quiet --quiet
scene() { printf '%s\n' "$(grep -v '^preset' tiny.toml)" "$@" > scene.toml; }
scene '[scene.keypoints]' 'law = "list"' 'points = [[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3.0]]'
refused "collinear keypoints" "lie on one line" "$P" sweep --config scene.toml --out s.csv
scene '[scene.keypoints]' 'law = "list"' 'points = [[0, 0, 0], [1e-15, 0, 0], [0, 1, 0], [0, 0, 1.0]]'
refused "keypoints 1e-15 apart" "one point twice" "$P" sweep --config scene.toml --out s.csv
scene '[scene.keypoints]' 'law = "list"' 'points = [[0, 0, 0], [1e-300, 0, 0], [0, 1e-300, 0], [0, 0, 1e-300]]'
refused "keypoints at 1e-300 scale" "too small to be resolved" "$P" sweep --config scene.toml --out s.csv
scene '[scene.camera]' 'fx = 1e308'
refused "a focal length of 1e308" "scene.camera.fx" "$P" sweep --config scene.toml --out s.csv
scene '[scene.camera]' 'width = 1' 'height = 1'
refused "a 1x1 image" "scene.camera.width and height" "$P" sweep --config scene.toml --out s.csv

echo "== sizes from the config, reads that fail"
scene '[scene.camera]' 'width = 100000' 'height = 100000'
refused "a 100000 x 100000 camera at stride 8" "a silhouette mask may hold" "$P" sweep --config scene.toml --out s.csv
scene '[scene.pose]' 'translation_min = [1000, 1000, 5]' 'translation_max = [1000, 1000, 5]'
refused "an object never in view" "the object is out of view" "$P" sweep --config scene.toml --quiet --out s.csv
truncate -s 2G zeros.pnw
sed 's|"w.pnw"|"zeros.pnw"|' net.toml > zeros.toml
refused "weights of 2 GB of zeros" "bad magic" "$P" sweep --config zeros.toml --quiet --out s.csv
rm -f zeros.pnw zeros.toml
$PY -c "
lines = open('problems.csv').read().split('\n')
i = next(k for k, l in enumerate(lines) if l.startswith('corr,'))
lines.insert(i, '# ' + 'x' * (17 << 20))
open('longline.csv', 'w').write('\n'.join(lines))
"
refused "a problems file with a 17 MB line in its middle" "a line longer than 16777216 bytes" \
  "$P" solve --solver epnp-all --in longline.csv --out e.csv
rm -f longline.csv
mkfifo fifo.csv
refused "a FIFO given as the problems file" "is not a regular file" "$P" solve --solver epnp-all --in fifo.csv --out e.csv
refused "a FIFO given as the config" "is not a regular file" "$P" sweep --config fifo.csv --out s.csv
rm -f fifo.csv

echo "== memory without bound"
refused "pnpbench.generate with 10^15 samples" "samples" "$py" "pnpbench.generate('$W/tiny.toml', samples=10**15)"
sed -e 's/^val_samples = .*/val_samples = 100000/' -e 's/^cluster_size = .*/cluster_size = 2000/' \
  -e 's/^val_noise_px = .*/val_noise_px = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]/' train.toml > hungry.toml
refused "a train config that needs 300 GB of validation sets" "would hold about" \
  "$P" train --config hungry.toml --overwrite --quiet

echo "== silent wrong results"
grep -v '^level,' problems.csv > nolevel.csv
"$P" score --problems nolevel.csv --estimates estimates.csv --out nolevel_summary.csv > /dev/null 2>&1
works "compare: the score of problems without level records against itself" "$P" compare nolevel_summary.csv nolevel_summary.csv
count=$((count + 1))
timeout 60 "$P" compare summary.csv nolevel_summary.csv > "$M/out" 2> "$M/err"
rc=$?
if [ $rc -eq 1 ] && grep -q "missing from the new CSV" "$M/out"; then echo "ok    compare: with against without level records: the levels' rows missing (exit 1)"
else bad "compare: with against without level records" "exit $rc"; fi
# summary.csv's columns: 8 failure_rate, 9 err3d_mean.
awk -F, 'BEGIN{OFS=","} NR==2{$8="nan"} {print}' summary.csv > nanbase.csv
refused "compare: a nan failure rate in the baseline" "column 'failure_rate' is nan at a level of 3 samples" \
  "$P" compare nanbase.csv summary.csv
awk -F, 'BEGIN{OFS=","} NR==2{$9="-0.5"} {print}' summary.csv > negbase.csv
refused "compare: a negative error in the baseline" "is negative" "$P" compare negbase.csv summary.csv
awk -F, 'BEGIN{OFS=","} NR==2{$8="inf"} {print}' summary.csv > infbase.csv
refused "compare: an infinite failure rate in the baseline" "is not a rate in [0, 1]" \
  "$P" compare infbase.csv summary.csv
"$P" sweep --config tiny.toml --shard 1/1 --quiet --out part.csv > /dev/null 2>&1
# A row's err3d made negative, the checksum recomputed (FNV-1a 64 of every other line: docs/reference.md).
$PY - << 'EOF'
lines = open("part.csv").read().splitlines(keepends=True)
i = next(k for k, l in enumerate(lines) if l[0].isdigit())
f = lines[i].split(",")
f[4] = "-0.5"
lines[i] = ",".join(f)
h = 1469598103934665603
for line in lines[:1] + lines[2:]:
    for b in line.encode():
        h = ((h ^ b) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
lines[1] = "# checksum fnv1a64 %016x\n" % h
open("doctored.csv", "w").write("".join(lines))
EOF
refused "merge: a doctored part with its checksum recomputed" "is negative" "$P" merge --out merged.csv doctored.csv

pose2=$(grep -m1 '^pose,0,' problems.csv)
awk -v p="$pose2" '{print} $0==p{print p}' problems.csv > twopose.csv
refused "a problems file with a second pose record" "pose" "$P" solve --solver epnp-all --in twopose.csv --out e.csv
sed '0,/^level,0,0,0,/s//level,0,0,nan,/' problems.csv > nanlevel.csv
refused "a problems file with a nan level" "noise_px" "$P" solve --solver epnp-all --in nanlevel.csv --out e.csv
sed '0,/^level,0,0,0,/s//level,0,0,-3,/' problems.csv > neglevel.csv
refused "a problems file with a negative level" "noise_px" "$P" solve --solver epnp-all --in neglevel.csv --out e.csv
awk -F, 'BEGIN{OFS=","} $1=="pose" && $2=="0"{$3=$3*2} {print}' problems.csv > notrot.csv
refused "a ground-truth R that is not a rotation" "rotation" "$P" score --problems notrot.csv --estimates estimates.csv --out s.csv
awk -F, 'BEGIN{OFS=","} $1=="pose" && $2=="0"{$14=-$14} {print}' problems.csv > behind.csv
refused "a ground truth with the object behind the camera" "behind the camera" \
  "$P" score --problems behind.csv --estimates estimates.csv --out s.csv
head -n -3 problems.csv > cut.csv
refused "a problems file cut short in its last problem" "cut short" "$P" solve --solver epnp-all --in cut.csv --out e.csv
refused "Problem(pose=...) with an R that is not a rotation" "rotation" \
  "$py" "pnpbench.Problem(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]), np.zeros((4, 5, 2)) + 300, np.ones((4, 5, 2)), pose=(2 * np.eye(3), np.array([0, 0, 5.0])))"
# Predicted points within 1e-5 px of a line: a degenerate image, a failure (with its reason), not a pose.
"$py" "
p = pnpbench.generate('$W/tiny.toml', samples=1)[0]
o = p.offsets.copy(); c = p.cells
pts = c + o
pts[..., 1] = 240 + 1e-6 * np.random.default_rng(1).standard_normal(pts[..., 1].shape)
q = pnpbench.Problem(p.keypoints, c, pts - c, pose=p.pose)
e = pnpbench.solve('epnp-all', [q])[0]
assert not e.success and 'degenerate' in e.message, (e.success, e.message, e.t)
" > "$M/out" 2> "$M/err"
rc=$?
count=$((count + 1))
if [ $rc -eq 0 ]; then echo "ok    nearly collinear predicted points: a failure named degenerate"
else bad "nearly collinear predicted points" "$(cat "$M/err")"; fi

echo "== the interpreter"
refused "Problem.__new__ alone, then read" "Problem" "$py" "q = pnpbench.Problem.__new__(pnpbench.Problem); print(q.keypoints)"
refused "Estimate.__new__ alone, then read" "Estimate" "$py" "q = pnpbench.Estimate.__new__(pnpbench.Estimate); print(q.R)"
cat > "$M/ctrlc.py" << EOF
import os, signal, threading, time, pnpbench
t = {}
def fire():
    time.sleep(2)
    t['sent'] = time.monotonic()
    os.kill(os.getpid(), signal.SIGINT)
threading.Thread(target=fire, daemon=True).start()
try:
    pnpbench.sweep('$W/big.toml', threads=1)
except KeyboardInterrupt:
    print('%.3f' % (time.monotonic() - t['sent']))
EOF
count=$((count + 1))
late=$(timeout 60 $PY "$M/ctrlc.py" 2> "$M/err")
if [ -n "$late" ] && awk -v s="$late" 'BEGIN{exit !(s < 1.0)}'; then echo "ok    Ctrl-C during pnpbench.sweep: KeyboardInterrupt after $late s"
else bad "Ctrl-C during pnpbench.sweep" "no KeyboardInterrupt within a second (got '$late')"; fi

echo "== names and caches"
limit=$(getconf NAME_MAX .)
at_limit=$(printf 'x%.0s' $(seq $((limit - 4)))).csv
count=$((count + 1))
if timeout 60 "$P" sweep --config tiny.toml --quiet --out "$at_limit" > "$M/out" 2> "$M/err" && [ -f "$at_limit" ]; then
  echo "ok    an --out name of $limit characters (the system's limit) is written"
  rm -f "$at_limit"
else bad "an --out name of $limit characters" "not written"; fi
refused "an --out name beyond the system's limit" "characters" "$P" sweep --config tiny.toml --out "x$at_limit"
mkdir -p one
cp tiny.toml one/
touch notadir
refused "reproduce --cache under a file, before any sweep" "cache" \
  "$P" reproduce --configs one --no-plots --cache notadir/c --out-dir out
mkdir -p cfgs
sed "s/^name = .*/name = \"$(printf 'y%.0s' $(seq 250))\"/" tiny.toml > cfgs/long.toml
refused "reproduce with a config of a very long name" "name" \
  "$P" reproduce --configs cfgs --no-plots --out-dir out --cache cache

echo "$((count - failed)) of $count hostile cases as they should be"
[ $failed -eq 0 ]
