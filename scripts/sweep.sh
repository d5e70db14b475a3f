#!/usr/bin/env bash
# The quality sweep: every planner from 30 random starts (seed 1) on each of the five fields,
# evaluated with recon-eval. Fields 1-3 use the fast model trained on that field, the test fields
# the model trained on field-3 (as in the source); episode-run's defaults (the smoother), or --recon insert
# for the source's reconstruction. Extra episode-run options (e.g. --known-params)
# go after the output directory. TOOL=diffdrive-sim runs the same sweep in high fidelity;
# SAVE_EVERY (300) keeps every N-th reconstructed frame (100 keeps those of the uncertainty steps).
#   scripts/sweep.sh OUT_DIR [episode-run options...]
set -euo pipefail
out=${1:?usage: scripts/sweep.sh OUT_DIR [episode-run options...]}
shift
BIN=${BIN:-build/tools}
TOOL=${TOOL:-episode-run}  # or diffdrive-sim (the same options, high fidelity)
DATA=${DATA:-data}
STARTS=${STARTS:-30}
SEED=${SEED:-1}
PLANNERS=${PLANNERS:-"dqn dqn-only lawnmower gradient random"}
FIELDS=${FIELDS:-"field-1 field-2 field-3 test-field-1 test-field-2"}
for f in $FIELDS; do
  case $f in
    field-1|field-2|field-3) w=$DATA/models/fast-$f.h5 ;;
    *) w=$DATA/models/fast-field-3.h5 ;;
  esac
  for p in $PLANNERS; do
    d=$out/$f/$p
    rm -rf "$d" && mkdir -p "$d"
    "$BIN/$TOOL" -q -f "$DATA/fields/$f.h5" --planner "$p" --weights "$w" --starts "$STARTS" --seed "$SEED" \
      --save-every "${SAVE_EVERY:-300}" -o "$d/ep.h5" "$@"
  done
  "$BIN/recon-eval" -q $(for p in $PLANNERS; do echo "$out/$f/$p/ep-*.h5"; done) | tee "$out/$f/summary.txt"
done
