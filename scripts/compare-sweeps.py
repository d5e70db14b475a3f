#!/usr/bin/env python3
"""Two sweeps' comparison tables (recon-eval --table-csv) read against each other by the quality
rule a change must keep (docs/recon.md "Speed and memory"): per cell, the mean final e_M/sum|z| no
more than --max-error-rise above the reference, the shares of v within 0.05 and theta within 10 %
no more than --max-share-drop below, and the final +-2 sigma coverage no lower (less a rounding
margin of --coverage-margin). Prints one row per cell; exit 6 when any cell breaks the rule, 2 on a
bad input. Beside the rule, not part of it: a cell whose map got worse mid-episode (issue 19's
figures: the share of episodes above the empty map up by more than --max-share-drop, or the largest
rise of the mean e_M/sum|z|(k) above its running minimum up by more than --max-rise) is noted.

  scripts/compare-sweeps.py REFERENCE.csv NEW.csv [--recon smoother]
"""
import argparse
import csv
import math
import sys


def read(path):
    try:
        with open(path, newline="") as f:
            return {(r["field"], r["planner"], r["recon"]): r for r in csv.DictReader(f)}
    except (OSError, KeyError, csv.Error) as e:
        print(f"compare-sweeps: {path}: not a recon-eval table ({e})", file=sys.stderr)
        sys.exit(2)


def num(row, key):
    try:
        return float(row[key])
    except (KeyError, ValueError):
        return math.nan


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("reference")
    ap.add_argument("new")
    ap.add_argument("--recon", default="smoother", help="the reconstruction whose cells are read (default smoother)")
    ap.add_argument("--max-error-rise", type=float, default=0.01)
    ap.add_argument("--max-share-drop", type=float, default=0.03)
    ap.add_argument("--coverage-margin", type=float, default=0.005)
    ap.add_argument("--max-rise", type=float, default=0.02, help="noted when the rise grows by more (default 0.02)")
    a = ap.parse_args()
    ref, new = read(a.reference), read(a.new)
    cells = sorted(c for c in ref if c[2] == a.recon)
    if not cells:
        print(f"compare-sweeps: no {a.recon} cells in {a.reference}", file=sys.stderr)
        return 2
    bad = mid = 0
    print(f"{'field':<14}{'planner':<11}{'final e_M/sum|z|':>22}{'v within 0.05':>18}{'theta within 10%':>20}"
          f"{'coverage':>18}  verdict")
    for c in cells:
        if c not in new:
            print(f"{c[0]:<14}{c[1]:<11} missing from {a.new}")
            bad += 1
            continue
        r, n = ref[c], new[c]
        e0, e1 = num(r, "final_mean"), num(n, "final_mean")
        v0, v1 = num(r, "v_within"), num(n, "v_within")
        t0, t1 = num(r, "theta_within"), num(n, "theta_within")
        c0, c1 = num(r, "coverage"), num(n, "coverage")
        why = []
        if e1 > e0 + a.max_error_rise:
            why.append("error")
        if v1 < v0 - a.max_share_drop:
            why.append("v")
        if t1 < t0 - a.max_share_drop:
            why.append("theta")
        if not math.isnan(c0) and not (c1 >= c0 - a.coverage_margin):
            why.append("coverage")
        bad += bool(why)
        a0, a1 = num(r, "above_empty"), num(n, "above_empty")
        r0, r1 = num(r, "rise"), num(n, "rise")
        note = ""
        if a1 > a0 + a.max_share_drop or r1 > r0 + a.max_rise:
            mid += 1
            note = f"; mid-episode worse: above the empty map {a0:.2f} -> {a1:.2f}, rise {r0:.3f} -> {r1:.3f}"
        print(f"{c[0]:<14}{c[1]:<11}{e0:>10.3f} -> {e1:<8.3f}{v0:>7.2f} -> {v1:<7.2f}{t0:>9.2f} -> {t1:<7.2f}"
              f"{c0:>7.3f} -> {c1:<7.3f}  {'worse: ' + ', '.join(why) if why else 'holds'}{note}")
    print(f"{len(cells) - bad} of {len(cells)} cells hold")
    if mid:
        print(f"{mid} of {len(cells)} cells worse mid-episode (noted, not part of the rule)")
    return 6 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
