#!/usr/bin/env python3
"""The experiment graph on a Slurm cluster (docs/experiments.md, "On a Slurm cluster").

Called by `make thesis ENGINE=slurm` and `make sweep ENGINE=slurm`, which pass the graph: its
fields, models and cells. What is already up to date (`make -q`) is left alone; the rest becomes

  fields   one job: adfield-gen for the fields that are missing or stale (make graph-fields);
  train-F  one job per model to (re)train (make DATA/models/fast-F.h5), after fields;
  episodes one job array per model (and one for the planners without a model): one task per
           cell x block of starts (scripts/run-cell.sh --block), capped by %N, each after the
           jobs that make its inputs (--dependency=afterok);
  final    one job after all of them: every cell finished from its blocks (run-cell.sh
           --finish), then the goal's make targets (comparison, figures, results page).

Every task writes the files, at the paths, the local engine writes. A block whose episodes are
all on disk, newer than its inputs and from the same run (starts, seed, model) is not submitted
again, so resubmitting after a failure reruns only what is missing. With --wait (the default)
the submitter follows the jobs, names every failed or cancelled array task by its index and its
cell, and prints a summary from sacct; it exits 1 when anything did not complete.
"""
import argparse
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from slurm_engine.common import Cell, die, say, write  # noqa: E402
from slurm_engine.follow import queued, report, wait  # noqa: E402
from slurm_engine.jobs import Submitter  # noqa: E402
from slurm_engine.plan import load_config, make_plan, prepare_parts  # noqa: E402


def parse(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("--goal", help="make targets the final job runs, space-separated")
    ap.add_argument("--data", required=True)
    ap.add_argument("--bin")
    ap.add_argument("--starts", type=int)
    ap.add_argument("--seed", type=int)
    ap.add_argument("--fields", default="", help="the graph's fields, space-separated")
    ap.add_argument("--models", default="", help="the graph's model files, space-separated")
    ap.add_argument("--cells", default="",
                    help="RECON/FIELD/PLANNER:MODEL:DEP, space-separated (DEP: the model it needs, or empty)")
    ap.add_argument("--make-var", action="append", default=[], help="VAR=VALUE passed to make in every job")
    ap.add_argument("--config", default="configs/slurm/defaults.toml")
    ap.add_argument("--set", action="append", default=[], help="KIND.KEY=VALUE over the config")
    ap.add_argument("--dry-run", action="store_true", help="print the sbatch lines, submit nothing")
    ap.add_argument("--no-wait", action="store_true", help="submit and return; report later with --report")
    ap.add_argument("--report", action="store_true", help="follow and report the last submission")
    ap.add_argument("--poll", type=float, default=5.0, help="seconds between squeue polls")
    a = ap.parse_args(argv)
    a.fields, a.models = a.fields.split(), a.models.split()
    if a.report:
        return a, []
    for opt in ("goal", "bin", "starts", "seed", "cells"):
        if getattr(a, opt) in (None, ""):
            die(f"--{opt} is needed to submit (the Makefile passes it: make thesis ENGINE=slurm)")
    if a.starts < 1:
        die(f"--starts {a.starts}: at least 1")
    cells = []
    for spec in a.cells.split():
        try:
            name, model, dep = spec.split(":")
            recon, fld, planner = name.split("/")
        except ValueError:
            die(f"--cells: '{spec}' is not RECON/FIELD/PLANNER:MODEL:DEP")
        cells.append(Cell(recon, fld, planner, model, dep))
    return a, cells


def main(argv):
    args, cells = parse(argv)
    cfg = load_config(args.config, args.set)
    slurm_dir = os.path.join(args.data, "slurm")
    last_path = os.path.join(slurm_dir, "last.json")
    if args.report:
        try:
            with open(last_path) as f:
                last = json.load(f)
        except OSError:
            die(f"{last_path}: no submission to report on")
        wait(last["jobs"], args.poll)
        return report(args, last["jobs"], last["dir"])
    if not args.dry_run:
        for tool in ("sbatch", "squeue", "sacct"):
            if subprocess.run(["which", tool], capture_output=True).returncode != 0:
                die(f"{tool} not found: ENGINE=slurm needs the Slurm client commands (and SLURM_CONF if the "
                    "cluster's config is not in /etc/slurm)")
        if os.path.exists(last_path):
            with open(last_path) as f:
                last = json.load(f)
            if queued([j["id"] for j in last["jobs"]]):
                die(f"submission {last['dir']} is still queued or running; wait for it "
                    f"(scripts/slurm-submit.py --report ...) or scancel it first", 1)
    plan = make_plan(args, cfg, cells)
    say(f"{len(plan.fields)} fields, {len(plan.models)} models, {len(plan.blocks)} blocks of "
        f"{cfg['episodes']['block']} starts in {len(plan.cells)} of {len(cells)} cells to run")
    os.makedirs(slurm_dir, exist_ok=True)
    if args.dry_run:
        sub_dir = os.path.join(slurm_dir, "dry-run")
    else:
        n = 1 + max([int(d) for d in os.listdir(slurm_dir) if d.isdigit()], default=0)
        sub_dir = os.path.join(slurm_dir, f"{n:03d}")
    os.makedirs(os.path.join(sub_dir, "logs"), exist_ok=True)
    prepare_parts(args, plan, args.dry_run)
    sub = Submitter(args, cfg, sub_dir, args.dry_run)
    sub.submit(plan, args.goal.split())
    if args.dry_run:
        say(f"dry run: nothing submitted; the job scripts are in {sub_dir}")
        return 0
    write(last_path, json.dumps({"dir": sub_dir, "jobs": sub.jobs}, indent=1))
    write(os.path.join(sub_dir, "submission.json"), json.dumps({"jobs": sub.jobs}, indent=1))
    say(f"submitted {', '.join(j['name'] + ' ' + j['id'] for j in sub.jobs)}; logs in {sub_dir}/logs")
    if args.no_wait:
        return 0
    wait(sub.jobs, args.poll)
    return report(args, sub.jobs, sub_dir)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
