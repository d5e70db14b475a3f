#!/usr/bin/env python3
"""Summary of a field suite's run (make suite; docs/experiments.md, "Field suites").

Reads recon-eval's comparison CSV of the suite's cells (one row per field x planner) and the
suite's configs (each field's theta, |v| and blob count), and writes Markdown:
  - per field: the fields' parameters, each planner's mean final e_M/sum|z|, and dqn's and the
    lawnmower's shares of v within 0.05 and theta within 10 %;
  - over fields, per planner: the median and the worst of the per-field means, the mean of the
    identification shares, and the share of fields where dqn's mean is below the planner's;
  - the targets of issue 22 (met or missed, with the figure);
  - dqn's median by kind of field (theta, |v|, blob count), to show where a target is missed.
  suite-summary.py COMPARISON.csv --configs configs/suite/test [--model NAME] -o SUMMARY.md
With --draws NAME=COMPARISON.csv ... (make suite-draws: the same suite with several trainings of
dqn's model), one row per model instead: dqn's median, worst and identification, the share of
fields where it is below each baseline, the targets met, and the span over the draws.
  suite-summary.py --draws fast-tune=A.csv fast-tune-s11=B.csv --configs configs/suite/test -o DRAWS.md
"""
import argparse
import csv
import glob
import math
import os
import statistics
import sys
import tomllib

BASELINES = ["dqn-only", "lawnmower", "gradient", "random"]


def die(msg):
    print(f"suite-summary: {msg}", file=sys.stderr)
    sys.exit(1)


def read_rows(path):
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        die(f"{path}: {e.strerror}")
    table = {}
    for r in rows:
        try:
            table[(r["field"], r["planner"])] = {k: float(r[k]) for k in ("final_mean", "v_within", "theta_within")}
        except (KeyError, ValueError):
            die(f"{path}: not recon-eval's --table-csv (field, planner, final_mean, v_within, theta_within)")
    return table


def read_fields(configs):
    fields = {}
    for p in sorted(glob.glob(os.path.join(configs, "*.toml"))):
        with open(p, "rb") as f:
            c = tomllib.load(f)
        v = c["physics"]["v"]
        fields[c["name"]] = {"theta": c["physics"]["theta"], "speed": math.hypot(v[0], v[1]),
                             "blobs": len(c.get("blob", []))}
    if not fields:
        die(f"{configs}: no field configs")
    return fields


def fmt(x, pct=False):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    return f"{100 * x:.0f} %" if pct else f"{x:.3f}"


def suite_planners(table, fields):
    """The suite's fields with a dqn row and the planners run on them (every row present)."""
    names = sorted(f for f in fields if (f, "dqn") in table)
    if not names:
        die("no dqn rows for the suite's fields")
    planners = ["dqn"] + [p for p in BASELINES if any((f, p) in table for f in names)]
    missing = [(f, p) for f in names for p in planners if (f, p) not in table]
    if missing:
        die(f"rows missing: {', '.join(f + '/' + p for f, p in missing[:5])}")
    return names, planners


def planner_stats(table, names, planners):
    """Per planner over the fields: median and worst mean final, mean identification shares, and the
    share of fields where dqn's mean final is below the planner's."""
    stats = {}
    for p in planners:
        finals = [table[(f, p)]["final_mean"] for f in names]
        wins = sum(table[(f, "dqn")]["final_mean"] < table[(f, p)]["final_mean"] for f in names) / len(names)
        stats[p] = {"median": statistics.median(finals), "worst": max(finals),
                    "v": statistics.fmean(table[(f, p)]["v_within"] for f in names),
                    "theta": statistics.fmean(table[(f, p)]["theta_within"] for f in names), "wins": wins}
    return stats


def summarise(table, fields, model):
    names, planners = suite_planners(table, fields)
    out = [f"# Field suite: {len(names)} fields, dqn with {model}", ""]
    out.append("Mean final e_M/Σ|z| per field (recon-eval over its starts; dqn bold where it is below every "
               "baseline); v, θ: the shares of episodes with v̂ within 0.05 and θ̂ within 10 %.")
    out.append("")
    head = ["field", "θ", "\\|v\\|", "blobs"] + planners + ["dqn v, θ", "lawnmower v, θ"]
    out.append("| " + " | ".join(head) + " |")
    out.append("|---|" + "---:|" * (len(head) - 1))
    for f in names:
        fp = fields[f]
        finals = [table[(f, p)]["final_mean"] for p in planners]
        best = min(finals[1:]) if len(finals) > 1 else math.inf
        cells = [f"**{fmt(x)}**" if i == 0 and x < best else fmt(x) for i, x in enumerate(finals)]
        idents = [f"{fmt(table[(f, p)]['v_within'], True)}, {fmt(table[(f, p)]['theta_within'], True)}"
                  if (f, p) in table else "—" for p in ("dqn", "lawnmower")]
        out.append(f"| {f} | {fp['theta']:.2f} | {fp['speed']:.2f} | {fp['blobs']} | " + " | ".join(cells) +
                   " | " + " | ".join(idents) + " |")
    out.append("")
    out.append("Over the fields:")
    out.append("")
    out.append("| planner | median | worst | v̂ within 0.05 | θ̂ within 10 % | fields where dqn is below |")
    out.append("|---|---:|---:|---:|---:|---:|")
    stats = planner_stats(table, names, planners)
    for p in planners:
        s, wins = stats[p], stats[p]["wins"]
        out.append(f"| {p} | {fmt(s['median'])} | {fmt(s['worst'])} | {fmt(s['v'], True)} | "
                   f"{fmt(s['theta'], True)} | {'—' if p == 'dqn' else fmt(wins, True)} |")
    out.append("")
    out += targets(stats, planners)
    out += by_kind(table, fields, names)
    return "\n".join(out) + "\n"


def target_rows(stats, planners):
    """Issue 22's targets: (what, measured, met, a share)."""
    d = stats["dqn"]
    # (what, measured, bound, at least (else at most), a share)
    rows = [("dqn: v̂ within 0.05 ≥ 90 %", d["v"], 0.90, True, True),
            ("dqn: θ̂ within 10 % ≥ 85 %", d["theta"], 0.85, True, True),
            ("dqn: median of the fields' mean final ≤ 0.10", d["median"], 0.10, False, False),
            ("dqn: worst field ≤ 0.30", d["worst"], 0.30, False, False)]
    if "lawnmower" in stats:
        rows.append(("dqn below the lawnmower on ≥ 80 % of fields", stats["lawnmower"]["wins"], 0.80, True, True))
    for p in planners:
        if p not in ("dqn", "lawnmower"):
            rows.append((f"dqn below {p} on ≥ 90 % of fields", stats[p]["wins"], 0.90, True, True))
    if "lawnmower" in stats:
        rows.append(("lawnmower: v̂ within 0.05 ≥ 80 %", stats["lawnmower"]["v"], 0.80, True, True))
        rows.append(("lawnmower: θ̂ within 10 % ≥ 75 %", stats["lawnmower"]["theta"], 0.75, True, True))
    return [(what, x, x >= bound if at_least else x <= bound, share) for what, x, bound, at_least, share in rows]


def targets(stats, planners):
    out = ["Targets (issue 22):", "", "| target | measured | |", "|---|---:|---|"]
    for what, x, met, share in target_rows(stats, planners):
        out.append(f"| {what} | {fmt(x, share)} | {'met' if met else '**missed**'} |")
    return out + [""]


def summarise_draws(draws, fields):
    """dqn with each model (name, table), one row each, and the span over them."""
    rows, names0 = [], None
    for model, table in draws:
        names, planners = suite_planners(table, fields)
        if names0 is not None and names != names0:
            die(f"{model}: not the same fields as {draws[0][0]}")
        names0 = names
        stats = planner_stats(table, names, planners)
        met = target_rows(stats, planners)
        rows.append((model, stats, planners, sum(m for _, _, m, _ in met), len(met)))
    planners = rows[0][2]
    if any(r[2] != planners for r in rows):
        die("the draws were not run with the same planners")
    cols = [("median", False), ("worst", False), ("v", True), ("theta", True)]
    out = [f"# Field suite: {len(names0)} fields, dqn with {len(draws)} draws of its model", "",
           "dqn's median and worst of the fields' mean final e_M/Σ|z|, its shares of v̂ within 0.05 and θ̂ "
           "within 10 %, the share of fields where it is below each baseline (the baselines need no model: "
           "the same runs for every draw), and issue 22's targets met.", ""]
    head = ["model", "median", "worst", "v̂ within 0.05", "θ̂ within 10 %"] + [f"below {p}" for p in planners[1:]]
    out += ["| " + " | ".join(head + ["targets met"]) + " |", "|---|" + "---:|" * len(head)]
    for model, stats, _, met, n in rows:
        d = stats["dqn"]
        cells = [fmt(d[k], pct) for k, pct in cols] + [fmt(stats[p]["wins"], True) for p in planners[1:]]
        out.append(f"| {model} | " + " | ".join(cells) + f" | {met} of {n} |")
    span = []
    for k, pct in cols:
        xs = [r[1]["dqn"][k] for r in rows]
        span.append(f"{fmt(min(xs), pct)}–{fmt(max(xs), pct)}")
    for p in planners[1:]:
        xs = [r[1][p]["wins"] for r in rows]
        span.append(f"{fmt(min(xs), True)}–{fmt(max(xs), True)}")
    mets = [r[3] for r in rows]
    out.append("| span | " + " | ".join(span) + f" | {min(mets)}–{max(mets)} |")
    return "\n".join(out) + "\n"


def by_kind(table, fields, names):
    kinds = [("θ < 1", lambda f: f["theta"] < 1), ("θ ≥ 1", lambda f: f["theta"] >= 1),
             ("\\|v\\| < 0.6", lambda f: f["speed"] < 0.6), ("\\|v\\| ≥ 0.6", lambda f: f["speed"] >= 0.6),
             ("1–2 blobs", lambda f: f["blobs"] <= 2), ("3–5 blobs", lambda f: f["blobs"] >= 3)]
    out = ["dqn by kind of field (median of the fields' mean final, worst, v̂ within 0.05):", "",
           "| fields | n | median | worst | v̂ within 0.05 |", "|---|---:|---:|---:|---:|"]
    for label, pick in kinds:
        sel = [f for f in names if pick(fields[f])]
        if not sel:
            continue
        finals = [table[(f, "dqn")]["final_mean"] for f in sel]
        v = statistics.fmean(table[(f, "dqn")]["v_within"] for f in sel)
        out.append(f"| {label} | {len(sel)} | {fmt(statistics.median(finals))} | {fmt(max(finals))} | {fmt(v, True)} |")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("csv", nargs="?")
    ap.add_argument("--configs", required=True)
    ap.add_argument("--model", default="?")
    ap.add_argument("--draws", nargs="+", metavar="NAME=CSV", help="one comparison table per model")
    ap.add_argument("-o", "--out", required=True)
    a = ap.parse_args()
    if (a.csv is None) == (a.draws is None):
        die("give one comparison table, or --draws NAME=CSV ...")
    if a.draws:
        draws = []
        for d in a.draws:
            name, sep, path = d.partition("=")
            if not sep or not name or not path:
                die(f"--draws {d}: expected NAME=CSV")
            draws.append((name, read_rows(path)))
        text = summarise_draws(draws, read_fields(a.configs))
    else:
        text = summarise(read_rows(a.csv), read_fields(a.configs), a.model)
    with open(a.out + ".tmp", "w") as f:
        f.write(text)
    os.replace(a.out + ".tmp", a.out)


if __name__ == "__main__":
    main()
