#!/usr/bin/env bash
# scripts/compare-sweeps.py on two tables made up here: the same table holds (exit 0); a cell whose
# error rises by 0.02, one whose v share drops 4 points and one whose coverage falls are each
# named (exit 6), while rises within the rule (0.009, 2 points) hold; insert rows are not read; a
# missing cell fails; a file that is no table is exit 2 with one line; worse mid-episode figures are
# noted without failing.
set -uo pipefail
cd "$(dirname "$0")/../.."
py=${PYTHON:-/usr/bin/python3}
d=$(mktemp -d /tmp/adfield-compare.XXXXXX)
trap 'rm -rf "$d"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
head="field,planner,recon,n,final_mean,v_within,theta_within,coverage"
{ echo "$head"
  echo "f1,dqn,smoother,30,0.100,1.00,0.90,0.900"
  echo "f1,lawnmower,smoother,30,0.200,0.80,0.70,0.800"
  echo "f2,dqn,smoother,30,0.050,0.97,0.97,0.920"
  echo "f2,dqn,insert,30,0.500,0.97,0.97,nan"; } > "$d/ref.csv"
out=$("$py" scripts/compare-sweeps.py "$d/ref.csv" "$d/ref.csv") || fail "the same table: exit $?"
grep -q "3 of 3 cells hold" <<< "$out" || fail "the same table: $out"
{ echo "$head"
  echo "f1,dqn,smoother,30,0.120,1.00,0.90,0.900"
  echo "f1,lawnmower,smoother,30,0.209,0.76,0.68,0.800"
  echo "f2,dqn,smoother,30,0.050,0.97,0.97,0.910"
  echo "f2,dqn,insert,30,0.900,0.10,0.10,nan"; } > "$d/new.csv"
out=$("$py" scripts/compare-sweeps.py "$d/ref.csv" "$d/new.csv"); rc=$?
[ "$rc" = 6 ] || fail "worse cells: exit $rc, want 6"
grep -E "^f1 +dqn .*worse: error$" <<< "$out" > /dev/null || fail "f1 dqn error not named: $out"
grep -E "^f1 +lawnmower .*worse: v$" <<< "$out" > /dev/null || fail "f1 lawnmower: only v is outside the rule: $out"
grep -E "^f2 +dqn .*worse: coverage$" <<< "$out" > /dev/null || fail "f2 dqn coverage not named: $out"
grep -q "0 of 3 cells hold" <<< "$out" || fail "count: $out"
head -3 "$d/new.csv" > "$d/short.csv"
"$py" scripts/compare-sweeps.py "$d/ref.csv" "$d/short.csv" > "$d/o.txt"; rc=$?
[ "$rc" = 6 ] && grep -q "missing from" "$d/o.txt" || fail "a missing cell: exit $rc"
echo "not a table" > "$d/bad.csv"
"$py" scripts/compare-sweeps.py "$d/bad.csv" "$d/ref.csv" > "$d/o.txt" 2> "$d/e.txt"; rc=$?
[ "$rc" = 2 ] && [ "$(wc -l < "$d/e.txt")" = 1 ] || fail "not a table: exit $rc, stderr $(cat "$d/e.txt")"
# Mid-episode figures are noted beside the rule: a rise up by 0.1 and one episode in 30 more above
# the empty map are named, the cell still holds; within 0.02 and 0.03 nothing is noted.
mhead="field,planner,recon,n,final_mean,v_within,theta_within,coverage,above_empty,rise"
{ echo "$mhead"
  echo "f1,dqn,smoother,30,0.100,1.00,0.90,0.900,0.10,0.050"
  echo "f2,dqn,smoother,30,0.100,1.00,0.90,0.900,0.10,0.050"; } > "$d/mref.csv"
{ echo "$mhead"
  echo "f1,dqn,smoother,30,0.100,1.00,0.90,0.900,0.1333,0.150"
  echo "f2,dqn,smoother,30,0.100,1.00,0.90,0.900,0.12,0.065"; } > "$d/mnew.csv"
out=$("$py" scripts/compare-sweeps.py "$d/mref.csv" "$d/mnew.csv") || fail "mid-episode only: exit $?, want 0"
grep -E "^f1 +dqn .*holds; mid-episode worse: above the empty map 0.10 -> 0.13, rise 0.050 -> 0.150$" <<< "$out" \
  > /dev/null || fail "f1's mid-episode figures not noted: $out"
grep -E "^f2 +dqn .*holds$" <<< "$out" > /dev/null || fail "f2 within the margins was noted: $out"
grep -q "1 of 2 cells worse mid-episode" <<< "$out" || fail "mid-episode count: $out"
echo "compare-sweeps: all checks passed"
