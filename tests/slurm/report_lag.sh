#!/usr/bin/env bash
# The Slurm engine's report when the accounting lags (no cluster: a made-up sacct on PATH). Seen in
# CI: a failed array task was missing from sacct's rows while its siblings were there, and the
# report left it out. Here task 2 is missing from the first three answers: the report waits and
# names all four. When sacct never shows it, the files on disk decide: missing outputs are named
# (NOT IN SACCT, with the log's last line), outputs on disk are not a failure.
set -uo pipefail
cd "$(dirname "$0")/../.."
py=${PYTHON:-/usr/bin/python3}
d=$(mktemp -d /tmp/adfield-report-lag.XXXXXX)
trap 'rm -rf "$d"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
mkdir -p "$d/bin" "$d/logs"
# Answers 1-3 lack task 2; later ones have it (unless NEVER is set).
cat > "$d/bin/sacct" <<'SH'
#!/bin/sh
n=$(cat "$LAGDIR/calls" 2>/dev/null || echo 0); n=$((n + 1)); echo "$n" > "$LAGDIR/calls"
echo "24_0|adfield-episodes|FAILED|3:0|00:00:00"
echo "24_1|adfield-episodes|FAILED|3:0|00:00:00"
if [ "$n" -gt 3 ] && [ -z "${NEVER:-}" ]; then echo "24_2|adfield-episodes|FAILED|3:0|00:00:00"; fi
echo "24_3|adfield-episodes|FAILED|3:0|00:00:00"
SH
chmod +x "$d/bin/sacct"
for i in 0 1 2 3; do echo "episode-run: model.h5: No such file or directory" > "$d/logs/ep-24_$i.out"; done
run() {  # $1: tries; prints the report's stderr and stdout
  rm -f "$d/calls"
  LAGDIR=$d PATH="$d/bin:$PATH" "$py" - "$d" "$1" <<'PY' 2>&1
import sys
sys.path.insert(0, "scripts")
from slurm_engine.follow import report
d, tries = sys.argv[1], int(sys.argv[2])
jobs = [{"name": "episodes", "id": "24", "kind": "episodes", "deps": [],
         "tasks": [f"smoother/field-1/dqn starts {2 * i}-{2 * i + 1}" for i in range(4)],
         "log": d + "/logs/ep-%A_%a.out", "outputs": [[f"{d}/out-{i}.h5"] for i in range(4)]}]
sys.exit(report(None, jobs, d, tries))
PY
}
out=$(run 10); rc=$?
[ "$rc" = 1 ] || fail "lagging accounting: exit $rc, want 1"
for i in 0 1 2 3; do
  grep -q "episodes task $i (smoother/field-1/dqn starts $((2 * i))-$((2 * i + 1))): FAILED 3:0; .*its log ends: episode-run: model.h5" <<< "$out" ||
    fail "lagging accounting: task $i not named: $out"
done
[ "$(cat "$d/calls")" -ge 4 ] || fail "the report did not wait for the missing task"
out=$(NEVER=1 run 3); rc=$?
[ "$rc" = 1 ] || fail "task never in sacct: exit $rc, want 1"
grep -q "episodes task 2 (smoother/field-1/dqn starts 4-5): NOT IN SACCT -; .*its log ends: episode-run" <<< "$out" ||
  fail "task never in sacct, outputs missing: not named: $out"
: > "$d/out-2.h5"
out=$(NEVER=1 run 3)
grep -q "task 2" <<< "$out" && fail "task never in sacct but its outputs on disk: named anyway: $out"
grep -q "task 1 " <<< "$out" || fail "the other failures are still named: $out"
# A task cancelled at its launch that ran to its end anyway (seen in CI): named, with its outputs
# said to be on disk; one whose outputs are missing is named without.
: > "$d/out-0.h5"
out=$(run 10); rc=$?
[ "$rc" = 1 ] || fail "failed tasks with outputs on disk: exit $rc, want 1"
grep -q "episodes task 0 (smoother/field-1/dqn starts 0-1): FAILED 3:0, but its outputs are all on disk (none of it runs again); log" <<< "$out" ||
  fail "a task whose outputs are on disk is not said to be complete: $out"
grep "episodes task 1 " <<< "$out" | grep -q "outputs are all on disk" && fail "task 1's outputs are missing: $out"
echo "report_lag: ok"
