#!/usr/bin/env bash
# scripts/suite-summary.py on a comparison table made up here, whose answers are known by hand:
# three fields, dqn and two baselines; the medians, worsts, win shares and identification means,
# the targets' verdicts and the by-kind rows must come out as computed below. A table without
# a planner's row, or not recon-eval's CSV, is one line and exit 1.
set -uo pipefail
cd "$(dirname "$0")/../.."
py=${PYTHON:-/usr/bin/python3}
d=$(mktemp -d /tmp/adfield-summary.XXXXXX)
trap 'rm -rf "$d"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
mkdir "$d/configs"
# theta, v, blobs per field: a (0.5, |v| 0.5, 1 blob), b (1.5, |v| 1.0, 3 blobs), c (2.0, |v| 0.3, 4 blobs)
field() {
  { echo "name = \"$1\""; echo "[physics]"; echo "theta = $2"; echo "v = [$3, $4]"
    for _ in $(seq "$5"); do echo "[[blob]]"; echo "row = 50"; done; } > "$d/configs/$1.toml"
}
field a 0.5 0.3 0.4 1
field b 1.5 0.6 0.8 3
field c 2.0 0.0 0.3 4
{
  echo "field,planner,recon,n,final_mean,v_within,theta_within"
  echo "a,dqn,smoother,10,0.08,1.0,0.9"
  echo "b,dqn,smoother,10,0.20,0.8,0.8"
  echo "c,dqn,smoother,10,0.35,0.9,1.0"
  echo "a,lawnmower,smoother,10,0.10,0.5,0.5"
  echo "b,lawnmower,smoother,10,0.15,0.7,0.6"
  echo "c,lawnmower,smoother,10,0.40,0.9,0.7"
  echo "a,random,smoother,10,0.90,0.0,0.1"
  echo "b,random,smoother,10,0.80,0.1,0.0"
  echo "c,random,smoother,10,0.70,0.2,0.2"
} > "$d/t.csv"
"$py" scripts/suite-summary.py "$d/t.csv" --configs "$d/configs" --model m -o "$d/s.md" || fail "the summary did not run"
has() { grep -qF -- "$1" "$d/s.md" || fail "missing: $1"; }
has "# Field suite: 3 fields, dqn with m"
has "| a | 0.50 | 0.50 | 1 | **0.080** | 0.100 | 0.900 | 100 %, 90 % | 50 %, 50 % |"
has "| c | 2.00 | 0.30 | 4 | **0.350** | 0.400 | 0.700 | 90 %, 100 % | 90 %, 70 % |"
has "| b | 1.50 | 1.00 | 3 | 0.200 | 0.150 | 0.800 | 80 %, 80 % | 70 %, 60 % |"
# Over fields: dqn median 0.20, worst 0.35, v mean 0.9, theta mean 0.9; dqn below the lawnmower
# on a and c (2 of 3), below random everywhere.
has "| dqn | 0.200 | 0.350 | 90 % | 90 % | — |"
has "| lawnmower | 0.150 | 0.400 | 70 % | 60 % | 67 % |"
has "| random | 0.800 | 0.900 | 10 % | 10 % | 100 % |"
has "| dqn: v̂ within 0.05 ≥ 90 % | 90 % | met |"
has "| dqn: θ̂ within 10 % ≥ 85 % | 90 % | met |"
has "| dqn: median of the fields' mean final ≤ 0.10 | 0.200 | **missed** |"
has "| dqn: worst field ≤ 0.30 | 0.350 | **missed** |"
has "| dqn below the lawnmower on ≥ 80 % of fields | 67 % | **missed** |"
has "| dqn below random on ≥ 90 % of fields | 100 % | met |"
has "| lawnmower: v̂ within 0.05 ≥ 80 % | 70 % | **missed** |"
has "| θ < 1 | 1 | 0.080 | 0.080 | 100 % |"
has "| θ ≥ 1 | 2 | 0.275 | 0.350 | 85 % |"
has "| 3–5 blobs | 2 | 0.275 | 0.350 | 85 % |"
grep -v "^b,random" "$d/t.csv" > "$d/u.csv"
msg=$("$py" scripts/suite-summary.py "$d/u.csv" --configs "$d/configs" -o "$d/u.md" 2>&1); status=$?
[ $status = 1 ] && [ "$msg" = "suite-summary: rows missing: b/random" ] || fail "a missing row: exit $status, '$msg'"
echo "x,y" > "$d/w.csv"; echo "1,2" >> "$d/w.csv"
msg=$("$py" scripts/suite-summary.py "$d/w.csv" --configs "$d/configs" -o "$d/w.md" 2>&1); status=$?
[ $status = 1 ] && [[ $msg == *"not recon-eval's --table-csv"* ]] || fail "a foreign CSV: exit $status, '$msg'"
[ ! -e "$d/u.md" ] && [ ! -e "$d/w.md" ] || fail "an output written on bad input"
# --draws: the same suite with a second model whose dqn ends at 0.12, 0.14, 0.25 (median 0.14,
# worst 0.25, now met; below the lawnmower on b and c); targets met 3 of 8, then 4 of 8.
sed -e "s/^a,dqn,smoother,10,0.08/a,dqn,smoother,10,0.12/" -e "s/^b,dqn,smoother,10,0.20/b,dqn,smoother,10,0.14/" \
  -e "s/^c,dqn,smoother,10,0.35/c,dqn,smoother,10,0.25/" "$d/t.csv" > "$d/t2.csv"
"$py" scripts/suite-summary.py --draws "m1=$d/t.csv" "m2=$d/t2.csv" --configs "$d/configs" -o "$d/d.md" ||
  fail "the draws summary did not run"
hasd() { grep -qF -- "$1" "$d/d.md" || fail "draws, missing: $1"; }
hasd "# Field suite: 3 fields, dqn with 2 draws of its model"
hasd "| model | median | worst | v̂ within 0.05 | θ̂ within 10 % | below lawnmower | below random | targets met |"
hasd "| m1 | 0.200 | 0.350 | 90 % | 90 % | 67 % | 100 % | 3 of 8 |"
hasd "| m2 | 0.140 | 0.250 | 90 % | 90 % | 67 % | 100 % | 4 of 8 |"
hasd "| span | 0.140–0.200 | 0.250–0.350 | 90 %–90 % | 90 %–90 % | 67 %–67 % | 100 %–100 % | 3–4 |"
msg=$("$py" scripts/suite-summary.py --draws "m1$d/t.csv" --configs "$d/configs" -o "$d/e.md" 2>&1); status=$?
[ $status = 1 ] && [[ $msg == *"expected NAME=CSV"* ]] || fail "a draw without a name: exit $status, '$msg'"
grep -v "^c," "$d/t2.csv" > "$d/t3.csv"
msg=$("$py" scripts/suite-summary.py --draws "m1=$d/t.csv" "m3=$d/t3.csv" --configs "$d/configs" -o "$d/f.md" 2>&1); status=$?
[ $status = 1 ] && [[ $msg == *"m3: not the same fields as m1"* ]] || fail "draws over other fields: exit $status, '$msg'"
[ ! -e "$d/e.md" ] && [ ! -e "$d/f.md" ] || fail "a draws output written on bad input"
echo "suite-summary: the made-up table's summary is the one computed by hand"
