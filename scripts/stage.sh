#!/usr/bin/env bash
# Runs one stage of an experiment (a sub-make) and prints its wall time: stage.sh NAME CMD...
set -uo pipefail
name=$1
shift
t0=$(date +%s.%N)
"$@"
status=$?
awk -v a="$t0" -v b="$(date +%s.%N)" -v n="$name" -v s="$status" \
  'BEGIN { printf "== stage %-9s %s in %7.1f s\n", n, (s == 0 ? "done" : "FAILED"), b - a }' >&2
exit $status
