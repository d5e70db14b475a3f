#!/usr/bin/env bash
# One cell of the experiment graph (docs/experiments.md): STARTS episodes of one planner on one
# field with one reconstruction, then their metrics. The episodes go to a temporary directory
# that is renamed when all are written; metrics.h5, the Makefile's target, is written last
# (atomically), so an interrupted cell leaves no target and is rerun whole on resume.
#   scripts/run-cell.sh DATA RECON FIELD PLANNER
# RECON: smoother (episode-run's default) | insert (--recon insert) | known (the smoother with
# --known-params, the upper bound). Environment: BIN, STARTS (30), SEED (1), SAVE_EVERY (300;
# the dqn cells keep frames 0, 100, 200, 300 for the figures), MODEL (the weights file),
# FIELD_DIR (DATA/fields).
set -euo pipefail
data=$1 recon=$2 field=$3 planner=$4
BIN=${BIN:-build/tools}
STARTS=${STARTS:-30}
SEED=${SEED:-1}
MODEL=${MODEL:?MODEL: the weights file}
FIELD_DIR=${FIELD_DIR:-$data/fields}
case $recon in
  smoother) opts=() ;;
  insert) opts=(--recon insert) ;;
  known) opts=(--known-params) ;;
  *) echo "run-cell: unknown reconstruction '$recon' (smoother | insert | known)" >&2; exit 2 ;;
esac
save=300
[ "$planner" = dqn ] && save=100
dir=$data/episodes/$recon/$field/$planner
tmp=$dir.tmp-$$
trap 'rm -rf "$tmp"' EXIT
rm -rf "$tmp" && mkdir -p "$tmp"
t0=$(date +%s.%N)
"$BIN/episode-run" -q -f "$FIELD_DIR/$field.h5" --planner "$planner" --weights "$MODEL" --starts "$STARTS" \
  --seed "$SEED" --threads 1 --save-every "$save" -o "$tmp/ep.h5" "${opts[@]}"
rm -rf "$dir" && mv "$tmp" "$dir"
"$BIN/recon-eval" -q "$dir"/ep-*.h5 --out-h5 "$dir/metrics.h5" --out-csv "$dir/metrics.csv" > "$dir/summary.txt"
awk -v a="$t0" -v b="$(date +%s.%N)" -v c="$recon/$field/$planner" -v n="$STARTS" \
  'BEGIN { printf "episodes: %-32s %d starts in %6.1f s\n", c, n, b - a }' >&2
