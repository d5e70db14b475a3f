#!/usr/bin/env bash
# The Slurm engine tested on a live cluster (make test-slurm; docs/experiments.md "On a Slurm
# cluster"). Starts a single-node Slurm on this machine (tests/slurm/cluster.sh), then:
#   1. a small sweep with the local engine: fields 1 and 3, dqn and the lawnmower, the smoother
#      and dqn with the true parameters, 4 starts, field-3's model trained (6 cells);
#   2. the same sweep submitted through the cluster (a fields job, a training job, two arrays of
#      2-start blocks after them, the final job after all): its files must equal the local ones
#      (tests/slurm/compare.py);
#   3. a task cancelled mid-run (scancel of one running array task): the report names it by its
#      index and cell (from sacct, and from the files on disk when sacct is refused), no half file
#      is left, a resubmission reruns only the missing blocks;
#   4. tasks that fail (the model file gone when they start): the report names them and the end
#      of their log, a resubmission once the model is back completes them;
#   5. a dry run submits nothing; a bad setting is refused with one line.
# After 2, 3 and 4 the outputs are compared with the local run again. Every daemon the cluster
# script started is stopped by its pid, and checked gone. 3.5-6 minutes on two cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
PYTHON=${PYTHON:-/usr/bin/python3}
tmp=$(mktemp -d /tmp/adfield-slurm.XXXXXX)
cluster=$tmp/cluster
pass=0
fail() { echo "test-slurm: FAILED: $*" >&2; exit 1; }
ok() { pass=$((pass + 1)); echo "test-slurm: ok: $*" >&2; }
cleanup() {
  status=$?
  pids=$(awk '{ print $2 }' "$cluster/started.pids" 2>/dev/null || true)
  bash tests/slurm/cluster.sh stop "$cluster" || true
  for p in $pids; do
    if kill -0 "$p" 2>/dev/null; then echo "test-slurm: daemon $p still running" >&2; status=1; fi
  done
  if [ $status -eq 0 ]; then rm -rf "$tmp"; else echo "test-slurm: files kept in $tmp" >&2; fi
  exit $status
}
trap cleanup EXIT

bash tests/slurm/cluster.sh start "$cluster"
# shellcheck disable=SC1091
source "$cluster/env"
DATA=$tmp/data
graph=(DATA="$DATA" FIELDS="field-1 field-3" PLANNERS="dqn lawnmower" RECONS=smoother TRAIN_FIELDS=field-3 STARTS=4
  PYTHON="$PYTHON" BUILD="${BUILD:-build}" WERROR="${WERROR:-OFF}")
slurm=(ENGINE=slurm SLURM_SET="episodes.block=2 episodes.max_running=2" "${graph[@]}")
submit() { make --no-print-directory sweep "${slurm[@]}" "$@"; }
report() { "$PYTHON" scripts/slurm-submit.py --report --data "$DATA" --poll 1; }
same_as_local() { "$PYTHON" tests/slurm/compare.py "$tmp/local" "$DATA" || fail "$1: outputs differ from the local run"; }
# The blocks of the given cells whose episodes are not all on disk (what a resubmission must run).
missing_blocks() {
  local n=0 c first i
  for c in "$@"; do
    for first in 0 2; do
      for i in $first $((first + 1)); do
        if [ ! -f "$DATA/parts/$c/$(printf 'ep-%03d.h5' "$i")" ]; then n=$((n + 1)); break; fi
      done
    done
  done
  echo $n
}
# Runs the report into $1, shows it, and fails unless it exits 1 (something did not complete).
report_expect_failure() {
  local log=$1 what=$2 status=0
  report > "$log" 2>&1 || status=$?
  cat "$log" >&2
  [ $status -eq 1 ] || fail "the report of $what exits $status, not 1"
}
wait_running() {  # the id (JOB_INDEX) of a running task of job name $1
  local id
  for _ in $(seq 300); do
    id=$(squeue -h -n "$1" -t RUNNING -o '%i' | head -1)
    [ -n "$id" ] && { echo "$id"; return 0; }
    sleep 0.2
  done
  fail "no task of $1 started running"
}

# A task cancelled while Slurm is still launching it can miss the signal and run to its end (seen
# once: cancelled at 0.0 s, its first line and both episodes written after): until the task's
# script has printed its first line ($1 = JOB_INDEX, as squeue's %i and the log's name give it).
wait_started() {
  for _ in $(seq 300); do
    grep -qs '^task ' "$DATA"/slurm/*/logs/*-"$1".out && return 0
    sleep 0.1
  done
  fail "task $1 never began its script"
}

# 1. The local engine.
make --no-print-directory sweep "${graph[@]}" > "$tmp/local.log" 2>&1 || { cat "$tmp/local.log"; fail "local sweep"; }
mv "$DATA" "$tmp/local"
ok "local sweep"

# 2. The same sweep through Slurm.
submit > "$tmp/submit-1.log" 2>&1 || { cat "$tmp/submit-1.log"; fail "Slurm sweep"; }
cat "$tmp/submit-1.log" >&2
grep -q "2 fields, 1 models, 12 blocks of 2 starts in 6 of 6 cells" "$tmp/submit-1.log" || fail "plan of the first submission"
grep -q "15 jobs and array tasks: 15 COMPLETED" "$tmp/submit-1.log" || fail "sacct summary of the first submission"
same_as_local "Slurm sweep"
ok "Slurm sweep: 15 jobs and tasks, outputs equal to the local run's"

# 3. A task cancelled mid-run.
rm -rf "$DATA"/episodes/smoother/field-{1,3}/lawnmower
submit SLURM_FLAGS=--no-wait > "$tmp/submit-2.log" 2>&1 || { cat "$tmp/submit-2.log"; fail "submission 2"; }
grep -q "0 fields, 0 models, 4 blocks of 2 starts in 2 of 6 cells" "$tmp/submit-2.log" || { cat "$tmp/submit-2.log"; fail "plan 2"; }
victim=$(wait_running adfield-episodes-no-model)
wait_started "$victim"
scancel "$victim"
echo "test-slurm: cancelled task $victim" >&2
report_expect_failure "$tmp/report-2.log" "a cancelled task"
grep -Eq "episodes-no-model task ${victim#*_} \(smoother/field-[13]/lawnmower starts [02]-[13]\): CANCELLED" "$tmp/report-2.log" ||
  fail "the report does not name the cancelled task ${victim#*_}"
grep -q "final (not run: a job it depends on did not complete): CANCELLED" "$tmp/report-2.log" || fail "the final job was not cancelled with its dependency"
for f in "$DATA"/parts/smoother/*/lawnmower/ep-*.h5; do
  [ -e "$f" ] || continue
  h5ls "$f" > /dev/null 2>&1 || fail "$f: a half-written episode file"
done
left=$(missing_blocks smoother/field-1/lawnmower smoother/field-3/lawnmower)
[ "$left" -ge 1 ] || fail "the cancelled task left no block missing"
# Without accounting (sacct refusing, as on a cluster without slurmdbd) the report comes from the
# files on disk and still names the task.
mkdir -p "$tmp/no-sacct"
printf '#!/bin/sh\necho "sacct: error: Slurm accounting storage is disabled" >&2\nexit 1\n' > "$tmp/no-sacct/sacct"
chmod +x "$tmp/no-sacct/sacct"
PATH="$tmp/no-sacct:$PATH" report_expect_failure "$tmp/report-2-disk.log" "a cancelled task, from disk"
grep -Eq "episodes-no-model task ${victim#*_} \(smoother/field-[13]/lawnmower starts [02]-[13]\): its outputs are missing" \
  "$tmp/report-2-disk.log" || fail "the report from disk does not name the cancelled task"
submit > "$tmp/submit-3.log" 2>&1 || { cat "$tmp/submit-3.log"; fail "resubmission after the cancel"; }
cat "$tmp/submit-3.log" >&2
grep -q "0 fields, 0 models, $left blocks of 2 starts in 2 of 6 cells" "$tmp/submit-3.log" ||
  fail "the resubmission does not rerun exactly the $left missing block(s)"
same_as_local "resubmission after the cancel"
ok "cancelled task $victim named, $left block(s) rerun, outputs equal to the local run's"

# 4. Tasks that fail: the model is gone when they start. A job holding every CPU keeps the array
# pending while the model is moved away.
rm -rf "$DATA"/episodes/smoother/field-{1,3}/dqn
blocker=$(sbatch --parsable --job-name=blocker --cpus-per-task="$(nproc)" --output=/dev/null --wrap "sleep 300")
wait_running blocker > /dev/null
submit SLURM_FLAGS=--no-wait > "$tmp/submit-4.log" 2>&1 || { cat "$tmp/submit-4.log"; fail "submission 4"; }
model=$DATA/models/fast-field-3.h5
mv "$model" "$tmp/model-away.h5"
scancel "$blocker"
report_expect_failure "$tmp/report-4.log" "failed tasks"
for i in 0 1 2 3; do
  grep -Eq "episodes-fast-field-3 task $i \(smoother/field-[13]/dqn starts [02]-[13]\): FAILED .*fast-field-3.h5" \
    "$tmp/report-4.log" || fail "the report does not name failed task $i with its log's last line"
done
mv "$tmp/model-away.h5" "$model"
submit > "$tmp/submit-5.log" 2>&1 || { cat "$tmp/submit-5.log"; fail "resubmission after the failure"; }
grep -q "0 fields, 0 models, 4 blocks of 2 starts in 2 of 6 cells" "$tmp/submit-5.log" || fail "plan 5"
same_as_local "resubmission after the failure"
ok "4 failed tasks named with the model's error, rerun once it was back, outputs equal to the local run's"

# 5. A dry run submits nothing; a bad setting is one line and exit 2.
rm -rf "$DATA"/episodes/smoother/field-1/dqn
before=$(sacct -X -n -a -o JobID | wc -l)
submit SLURM_FLAGS=--dry-run > "$tmp/dry.log" 2>&1 || fail "dry run"
grep -q "^sbatch --parsable --job-name=adfield-episodes-fast-field-3 .*--array=0-1%2 " "$tmp/dry.log" || fail "dry run's lines"
[ "$(sacct -X -n -a -o JobID | wc -l)" -eq "$before" ] || fail "the dry run submitted something"
set +e
submit SLURM_SET="episodes.block=0" > "$tmp/bad.log" 2>&1
status=$?
set -e
grep -q "slurm-submit: episodes.block = 0: at least 1" "$tmp/bad.log" && [ $status -ne 0 ] || fail "a bad block size"
ok "dry run submits nothing; episodes.block=0 refused"
echo "test-slurm: $pass checks passed" >&2
