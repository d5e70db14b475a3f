#!/usr/bin/env bash
# The regression gate must fail on a deliberate break: scripts/regress.sh on field-1 (its 30
# starts, the committed references) once as it is (must pass) and once with identification
# switched off (--gate-v-max 0.001 accepts no estimate: must exit 6 naming v_within).
#   tests/regress/break.sh BIN_DIR
set -uo pipefail
bin=${1:?usage: break.sh BIN_DIR}
cd "$(dirname "$0")/../.."
out=$(mktemp -d /tmp/adfield-regress-break.XXXXXX)
trap 'rm -rf "$out"' EXIT
run() { BIN=$bin FIELDS=field-1 REGRESS_SPEED=0 OUT=$out/run bash scripts/regress.sh > "$out/stdout" 2> "$out/stderr"; }

run; status=$?
if [ $status != 0 ]; then
  echo "FAIL: the unbroken run did not pass the gate (exit $status):"; cat "$out/stderr"; exit 1
fi
REGRESS_OPTS="--gate-v-max 0.001" run; status=$?
if [ $status != 6 ]; then
  echo "FAIL: with identification off the gate exited $status, not 6:"; cat "$out/stderr"; exit 1
fi
for want in "field-1 | dqn | smoother | v_within: 1 -> 0" "field-1 | dqn | smoother | final_mean:"; do
  if ! grep -qF "$want" "$out/stderr"; then
    echo "FAIL: the gate's messages do not name '$want':"; cat "$out/stderr"; exit 1
  fi
done
echo "the gate passed the unbroken run and failed the broken one:"
grep 'regression:' "$out/stderr"
