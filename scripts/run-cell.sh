#!/usr/bin/env bash
# One cell of the experiment graph (docs/experiments.md): STARTS episodes of one planner on one
# field with one reconstruction, then their metrics.
#   scripts/run-cell.sh DATA RECON FIELD PLANNER                  the whole cell (the local engine)
#   scripts/run-cell.sh --block FIRST-LAST DATA RECON FIELD PLANNER   starts FIRST..LAST only
#   scripts/run-cell.sh --finish DATA RECON FIELD PLANNER         the cell from its complete blocks
# The episodes are written to DATA/parts/RECON/FIELD/PLANNER/ (each file atomically, by
# episode-run), then moved to DATA/episodes/RECON/FIELD/PLANNER/ once all STARTS are there, and
# metrics.h5, the Makefile's target, is written last (atomically): an interrupted cell leaves no
# target. The whole cell clears its parts first. The Slurm engine (scripts/slurm-submit.py) runs
# one array task per block and --finish in its dependent job; both engines run the same
# episode-run command (--only is not recorded in the files), so they write the same bytes.
# RECON: smoother (episode-run's default) | insert (--recon insert) | known (the smoother with
# --known-params, the upper bound). Environment: BIN, STARTS (30), SEED (1), MODEL (the weights
# file; empty for planners without one), FIELD_DIR (DATA/fields). The dqn cells keep frames 0, 100, 200, 300 for the figures.
set -euo pipefail
mode=whole only=()
case ${1:-} in
  --block) mode=block only=(--only "${2:?run-cell: --block FIRST-LAST}"); shift 2 ;;
  --finish) mode=finish; shift ;;
esac
[ $# -eq 4 ] || { echo "usage: run-cell.sh [--block FIRST-LAST | --finish] DATA RECON FIELD PLANNER" >&2; exit 2; }
data=$1 recon=$2 field=$3 planner=$4
BIN=${BIN:-build/tools}
STARTS=${STARTS:-30}
SEED=${SEED:-1}
FIELD_DIR=${FIELD_DIR:-$data/fields}
case $recon in
  smoother) opts=() ;;
  insert) opts=(--recon insert) ;;
  known) opts=(--known-params) ;;
  *) echo "run-cell: unknown reconstruction '$recon' (smoother | insert | known)" >&2; exit 2 ;;
esac
save=300
[ "$planner" = dqn ] && save=100
cell=$recon/$field/$planner
dir=$data/episodes/$cell
parts=$data/parts/$cell

run() {  # the episodes of this block (or all) into $parts
  # Another cell finishing at the same moment removes the empty parents of its parts (finish), which
  # can make this mkdir -p fail half way (make -j2 thesis did once): try again before giving up.
  local try
  for try in 1 2 3; do mkdir -p "$parts" 2>/dev/null && break; done
  [ -d "$parts" ] || { echo "run-cell: $cell: cannot create $parts" >&2; exit 3; }
  local weights=()
  [ -n "${MODEL:-}" ] && weights=(--weights "$MODEL")
  "$BIN/episode-run" -q -f "$FIELD_DIR/$field.h5" --planner "$planner" "${weights[@]}" \
    --starts "$STARTS" --seed "$SEED" --threads 1 --save-every "$save" -o "$parts/ep.h5" "${opts[@]}" "${only[@]}"
}

finish() {  # exactly ep-000 .. ep-(STARTS-1) from $parts into $dir, then the metrics
  local i f
  new=$dir.new-$$
  trap 'rm -rf "$new"' EXIT
  rm -rf "$new" && mkdir -p "$new"
  for ((i = 0; i < STARTS; i++)); do
    f=$(printf 'ep-%03d.h5' "$i")
    [ -f "$parts/$f" ] || { echo "run-cell: $cell: $parts/$f missing (a block did not finish)" >&2; exit 3; }
    ln "$parts/$f" "$new/$f"
  done
  rm -rf "$dir" && mv "$new" "$dir" && rm -rf "$parts"
  rmdir -p --ignore-fail-on-non-empty "$(dirname "$parts")"
  "$BIN/recon-eval" -q "$dir"/ep-*.h5 --out-h5 "$dir/metrics.h5" --out-csv "$dir/metrics.csv" > "$dir/summary.txt"
}

t0=$(date +%s.%N)
case $mode in
  whole) rm -rf "$parts"; run; finish ;;
  block) run ;;
  finish) finish ;;
esac
what="$STARTS starts"
[ "$mode" = block ] && what="starts ${only[1]}"
[ "$mode" = finish ] && what="finished"
awk -v a="$t0" -v b="$(date +%s.%N)" -v c="$cell" -v w="$what" \
  'BEGIN { printf "episodes: %-32s %s in %6.1f s\n", c, w, b - a }' >&2
