#!/usr/bin/env bash
# The regression gate (docs/experiments.md "The regression gate"): 30 fixed random starts (seed 1)
# on each of the five fields, the full algorithm (dqn, smoother) and the lawnmower with the
# source's reconstruction (insert), with the committed model tests/regress/model-field-3.h5; the
# comparison table against tests/regress/reference.csv (recon-eval --baseline), then the speed
# ratios of bench-gate against tests/regress/speed.csv. Exit 0: nothing regressed; 6: a metric
# or a speed ratio regressed (each named on stderr); anything else: the gate could not run.
#   scripts/regress.sh            run the gate
#   scripts/regress.sh --update   run it and write this run's figures as the new references
# Environment: BIN, BENCH (build dirs), OUT (data/regress), JOBS (2), FIELDS (the five),
# REGRESS_OPTS (extra episode-run options for every run, e.g. a deliberate break),
# REGRESS_SPEED (1; 0 skips the speed ratios).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/tools}
BENCH=${BENCH:-build/bench}
OUT=${OUT:-data/regress}
JOBS=${JOBS:-2}
ALL_FIELDS="field-1 field-2 field-3 test-field-1 test-field-2"
FIELDS=${FIELDS:-$ALL_FIELDS}
REGRESS_OPTS=${REGRESS_OPTS:-}
REGRESS_SPEED=${REGRESS_SPEED:-1}
REF=tests/regress
MODEL=$REF/model-field-3.h5
SPEED_FACTOR=2  # a speed ratio fails above this many times its reference (docs/experiments.md)
update=0
case "${1:-}" in
  --update) update=1 ;;
  "") ;;
  *) echo "regress: unknown argument '$1' (usage: scripts/regress.sh [--update])" >&2; exit 2 ;;
esac
full=0
[ "$FIELDS" = "$ALL_FIELDS" ] && [ -z "$REGRESS_OPTS" ] && full=1
if [ $update = 1 ] && [ $full = 0 ]; then
  echo "regress: --update takes the full scope only (no FIELDS subset, no REGRESS_OPTS)" >&2
  exit 2
fi

now() { date +%s.%N; }
t_start=$(now)
stage() {  # stage NAME START: a progress line with the stage's wall time
  awk -v a="$2" -v b="$(now)" -v n="$1" 'BEGIN { printf "regress: %-9s %6.1f s\n", n, b - a }' >&2
}

rm -rf "$OUT" && mkdir -p "$OUT/fields"
t=$(now)
for f in $FIELDS; do
  "$BIN/adfield-gen" -q -c "configs/$f.toml" -o "$OUT/fields/$f.h5"
done
stage fields "$t"

t=$(now)
for f in $FIELDS; do
  for run in "dqn" "lawnmower --recon insert"; do
    set -- $run
    d=$OUT/episodes/$f/$1${2:+-insert}
    mkdir -p "$d"
    # shellcheck disable=SC2086  # REGRESS_OPTS is a list of options
    "$BIN/episode-run" -q -f "$OUT/fields/$f.h5" --planner $run --weights "$MODEL" --starts 30 --seed 1 \
      --threads "$JOBS" --save-every 0 -o "$d/ep.h5" $REGRESS_OPTS
  done
done
stage episodes "$t"

status=0
t=$(now)
gate=(--baseline "$REF/reference.csv")
[ $update = 1 ] && gate=()
[ $full = 1 ] && [ $update = 0 ] && gate+=(--require-all)
"$BIN/recon-eval" --table "$OUT"/episodes/*/*/ep-*.h5 --table-csv "$OUT/comparison.csv" \
  --table-h5 "$OUT/comparison.h5" "${gate[@]}" > "$OUT/comparison.md" || status=$?
cat "$OUT/comparison.md"
stage eval "$t"
[ $status = 0 ] || [ $status = 6 ] || exit $status

if [ "$REGRESS_SPEED" = 1 ]; then
  t=$(now)
  "$BENCH/bench-gate" "$OUT/fields/field-1.h5" 3 | tee "$OUT/speed.txt"
  if [ $update = 0 ]; then
    while read -r _ name ratio; do
      ref=$(awk -F, -v n="$name" '$1 == n { print $2 }' "$REF/speed.csv")
      if [ -z "$ref" ]; then
        echo "regress: $REF/speed.csv has no ratio '$name' (update the references)" >&2
        exit 3
      fi
      if awk -v r="$ratio" -v f="$SPEED_FACTOR" -v ref="$ref" 'BEGIN { exit !(r > f * ref) }'; then
        echo "regress: speed regression: $name ratio $ratio > $SPEED_FACTOR x reference $ref (bench/gate)" >&2
        status=6
      else
        echo "regress: speed $name ratio $ratio (reference $ref, allowed up to $SPEED_FACTOR x)" >&2
      fi
    done < <(grep '^ratio ' "$OUT/speed.txt")
  fi
  stage speed "$t"
fi

if [ $update = 1 ]; then
  cp "$OUT/comparison.csv" "$REF/reference.csv"
  { echo "name,ratio"; grep '^ratio ' "$OUT/speed.txt" | awk '{ print $2 "," $3 }'; } > "$REF/speed.csv"
  echo "regress: references written to $REF/reference.csv and $REF/speed.csv: review the diff and commit them" \
       "on their own, saying why the numbers moved" >&2
fi
stage total "$t_start"
if [ $status = 0 ]; then echo "regress: passed" >&2; else echo "regress: FAILED (exit $status)" >&2; fi
exit $status
