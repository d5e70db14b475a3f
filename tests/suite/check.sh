#!/usr/bin/env bash
# The field suites are fixed: scripts/field-suite.py draws configs/suite/tune and configs/suite/test
# again from their seeds, byte for byte; every field of both generates (adfield-gen exits 0); a
# suite drawn with another seed differs; a bad --count is one line and exit 1.
#   tests/suite/check.sh BIN_DIR
set -uo pipefail
bin=${1:?usage: check.sh BIN_DIR}
cd "$(dirname "$0")/../.."
out=$(mktemp -d /tmp/adfield-suite.XXXXXX)
trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
py=${PYTHON:-/usr/bin/python3}
$py scripts/field-suite.py tune --seed 101 -o "$out/tune" 2> /dev/null || fail "the tune suite did not draw"
$py scripts/field-suite.py test --seed 202 -o "$out/test" 2> /dev/null || fail "the test suite did not draw"
diff -r configs/suite/tune "$out/tune" > /dev/null || fail "configs/suite/tune is not what seed 101 draws"
diff -r configs/suite/test "$out/test" > /dev/null || fail "configs/suite/test is not what seed 202 draws"
[ "$(ls configs/suite/tune | wc -l)" -ge 20 ] && [ "$(ls configs/suite/test | wc -l)" -ge 20 ] || fail "fewer than 20 fields"
$py scripts/field-suite.py tune --seed 102 -o "$out/other" 2> /dev/null || fail "seed 102 did not draw"
diff -r configs/suite/tune "$out/other" > /dev/null && fail "another seed drew the same suite"
for f in configs/suite/tune/*.toml configs/suite/test/*.toml; do
  "$bin/adfield-gen" -q -c "$f" -o "$out/$(basename "$f" .toml).h5" || fail "adfield-gen rejected $f"
done
msg=$($py scripts/field-suite.py x --seed 1 --count 0 -o "$out/x" 2>&1); status=$?
[ $status = 1 ] && [ "$msg" = "field-suite: --count must be in 1..99 (got 0)" ] || fail "--count 0: exit $status, '$msg'"
echo "suite: both suites reproduce, all $(ls "$out"/*.h5 | wc -l) fields generate"
