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
import concurrent.futures
import json
import os
import shlex
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass, field

KINDS = ("fields", "train", "episodes", "final")
RESOURCE_FLAGS = {"partition": "--partition", "account": "--account", "time": "--time", "mem": "--mem",
                  "cpus": "--cpus-per-task"}


def die(msg, code=2):
    print(f"slurm-submit: {msg}", file=sys.stderr)
    sys.exit(code)


def say(msg):
    print(f"slurm: {msg}", file=sys.stderr, flush=True)


@dataclass
class Cell:
    recon: str
    field: str
    planner: str
    model: str  # the weights file run-cell passes (every cell records it)
    dep: str  # the model it depends on, "" for planners without one

    @property
    def name(self):
        return f"{self.recon}/{self.field}/{self.planner}"


@dataclass
class Block:
    cell: Cell
    first: int
    last: int


@dataclass
class Plan:
    fields: list = field(default_factory=list)  # field targets to make
    models: list = field(default_factory=list)  # model targets to train
    cells: list = field(default_factory=list)  # cells to finish
    blocks: list = field(default_factory=list)  # blocks to run


def load_config(path, sets):
    try:
        with open(path, "rb") as f:
            cfg = tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as e:
        die(f"{path}: {e}")
    for s in sets:
        key, eq, value = s.partition("=")
        kind, dot, name = key.partition(".")
        if not eq or not dot or kind not in ("all",) + KINDS or not name:
            die(f"--set {s}: give KIND.KEY=VALUE, KIND one of all, {', '.join(KINDS)}")
        cfg.setdefault(kind, {})[name] = value
    for kind, table in cfg.items():
        if kind not in ("all",) + KINDS:
            die(f"{path}: unknown table [{kind}] (all, {', '.join(KINDS)})")
        for name in table:
            if name not in RESOURCE_FLAGS and not (kind == "episodes" and name in ("block", "max_running")):
                die(f"{path}: [{kind}] {name}: unknown key ({', '.join(RESOURCE_FLAGS)}; episodes also block, "
                    "max_running)")
    ep = cfg.setdefault("episodes", {})
    for key, low in (("block", 1), ("max_running", 0)):
        try:
            ep[key] = int(ep.get(key, 10 if key == "block" else 0))
        except ValueError:
            die(f"episodes.{key} = {ep[key]!r}: a whole number")
        if ep[key] < low:
            die(f"episodes.{key} = {ep[key]}: at least {low}")
    return cfg


def resources(cfg, kind):
    merged = dict(cfg.get("all", {}))
    merged.update(cfg.get(kind, {}))
    return [f"{flag}={merged[k]}" for k, flag in RESOURCE_FLAGS.items() if str(merged.get(k, "")) != ""]


class Graph:
    """The Makefile's view of what is up to date (make -q), with the variables it was called with."""

    def __init__(self, args):
        self.args = args
        self.env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}

    def make_cmd(self, *targets, query=False):
        return ["make", "--no-print-directory"] + (["-q"] if query else []) + self.args.make_var + list(targets)

    def up_to_date(self, targets):
        def q(t):
            return subprocess.run(self.make_cmd(t, query=True), env=self.env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL).returncode == 0
        with concurrent.futures.ThreadPoolExecutor(8) as pool:
            return dict(zip(targets, pool.map(q, targets)))


def parts_dir(args, cell):
    return os.path.join(args.data, "parts", cell.recon, cell.field, cell.planner)


def episode_file(args, cell, i):
    return os.path.join(parts_dir(args, cell), f"ep-{i:03d}.h5")


def run_stamp(args, cell):
    return {"starts": args.starts, "seed": args.seed, "model": cell.model}


def block_done(args, cell, b, newest_input):
    for i in range(b.first, b.last + 1):
        try:
            if os.path.getmtime(episode_file(args, cell, i)) < newest_input:
                return False
        except OSError:
            return False
    return True


def cell_inputs(args, cell):
    return [os.path.join(args.data, "fields", cell.field + ".h5"), os.path.join(args.bin, "episode-run"),
            "scripts/run-cell.sh"] + ([cell.dep] if cell.dep else [])


def make_plan(args, cfg, cells):
    g = Graph(args)
    # Any model a cell needs, whether or not the goal lists it (a test field runs field-3's).
    args.models += sorted({c.dep for c in cells if c.dep} - set(args.models))
    field_targets = [os.path.join(args.data, "fields", f + ".h5") for f in args.fields]
    metrics = {c.name: os.path.join(args.data, "episodes", c.name, "metrics.h5") for c in cells}
    fresh = g.up_to_date(field_targets + args.models + list(metrics.values()))
    plan = Plan()
    plan.fields = [f for f in field_targets if not fresh[f]]
    plan.models = [m for m in args.models if not fresh[m]]
    size = cfg["episodes"]["block"]
    for c in cells:
        if fresh[metrics[c.name]]:
            continue
        plan.cells.append(c)
        rebuilt = bool(plan.fields) or c.dep in plan.models
        stamp_path = os.path.join(parts_dir(args, c), "run.json")
        try:
            with open(stamp_path) as f:
                same_run = json.load(f) == run_stamp(args, c)
        except (OSError, ValueError):
            same_run = False
        newest = max((os.path.getmtime(p) for p in cell_inputs(args, c) if os.path.exists(p)), default=0)
        for first in range(0, args.starts, size):
            b = Block(c, first, min(first + size, args.starts) - 1)
            if rebuilt or not same_run or not block_done(args, c, b, newest):
                plan.blocks.append(b)
    return plan


def prepare_parts(args, plan, dry):
    """Clears the parts of a cell from another run (starts, seed, model) and stamps this run's."""
    for c in plan.cells:
        d = parts_dir(args, c)
        stamp_path = os.path.join(d, "run.json")
        try:
            with open(stamp_path) as f:
                same = json.load(f) == run_stamp(args, c)
        except (OSError, ValueError):
            same = False
        if dry or same:
            continue
        subprocess.run(["rm", "-rf", d], check=True)
        os.makedirs(d)
        with open(stamp_path + ".tmp", "w") as f:
            json.dump(run_stamp(args, c), f)
        os.replace(stamp_path + ".tmp", stamp_path)


def script(lines):
    return "#!/usr/bin/env bash\nset -euo pipefail\nunset MAKEFLAGS MFLAGS MAKELEVEL\n" + "\n".join(lines) + "\n"


def write(path, text, mode=0o644):
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.chmod(path + ".tmp", mode)
    os.replace(path + ".tmp", path)


class Submitter:
    def __init__(self, args, cfg, sub_dir, dry):
        self.args, self.cfg, self.dir, self.dry = args, cfg, sub_dir, dry
        self.jobs = []  # {"name", "id", "kind", "tasks": [descriptions] for arrays}
        self.repo = os.getcwd()

    def sbatch(self, kind, name, body, deps=(), array=None, tasks=None, outputs=None):
        path = os.path.join(self.dir, name + ".sbatch")
        write(path, script(body), 0o755)
        logs = os.path.join(self.dir, "logs", name + ("-%A_%a" if array else "-%j") + ".out")
        cmd = ["sbatch", "--parsable", f"--job-name=adfield-{name}", f"--chdir={self.repo}", f"--output={logs}"]
        cmd += resources(self.cfg, kind)
        if array:
            cmd.append(f"--array={array}")
        ids = [j["id"] for j in self.jobs if j["name"] in deps]
        if deps:
            cmd += ["--dependency=afterok:" + ":".join(ids), "--kill-on-invalid-dep=yes"]
        cmd.append(path)
        if self.dry:
            print(" ".join(shlex.quote(a) for a in cmd))
            job_id = f"${{{name.upper().replace('-', '_')}}}"
        else:
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                die(f"sbatch {name}: {r.stderr.strip() or r.stdout.strip()}", 1)
            job_id = r.stdout.strip().split(";")[0]
        # outputs: per array task (or for the job) the files that show it finished, for a report
        # without sacct.
        self.jobs.append({"name": name, "id": job_id, "kind": kind, "tasks": tasks or [], "log": logs,
                          "deps": list(deps), "outputs": outputs or []})
        return name

    def env_line(self, model_expr):
        """run-cell.sh's environment; model_expr is already shell-quoted."""
        a = self.args
        return (f"BIN={shlex.quote(a.bin)} STARTS={a.starts} SEED={a.seed} MODEL={model_expr} "
                f"FIELD_DIR={shlex.quote(os.path.join(a.data, 'fields'))}")

    def make_line(self, targets):
        return " ".join(shlex.quote(x) for x in Graph(self.args).make_cmd(*targets))

    def submit(self, plan, goal_targets):
        a = self.args
        fields_job = []
        if plan.fields:
            fields_job = [self.sbatch("fields", "fields", [self.make_line(["graph-fields"])])]
        train = {}
        for m in plan.models:
            stem = os.path.basename(m)[:-3]
            png = os.path.join(os.path.dirname(m), stem + "-training.png")
            train[m] = self.sbatch("train", "train-" + stem, [self.make_line([m, png])], deps=fields_job)
        groups = {}
        for b in plan.blocks:
            groups.setdefault(b.cell.dep, []).append(b)
        arrays = []
        cap = self.cfg["episodes"]["max_running"]
        for dep, blocks in sorted(groups.items()):
            name = "episodes-" + (os.path.basename(dep)[:-3] if dep else "no-model")
            table = os.path.join(self.dir, name + ".tasks")
            write(table, "".join(f"{b.cell.name} {b.first}-{b.last} {b.cell.model}\n" for b in blocks))
            body = [f'read -r cell range model < <(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" {shlex.quote(table)})',
                    'IFS=/ read -r recon field planner <<< "$cell"',
                    'echo "task $SLURM_ARRAY_TASK_ID: $cell starts $range on $(hostname)"',
                    f'{self.env_line(chr(34) + "$model" + chr(34))} '
                    f'bash scripts/run-cell.sh --block "$range" {shlex.quote(a.data)} "$recon" "$field" "$planner"']
            deps = fields_job + ([train[dep]] if dep in train else [])
            array = f"0-{len(blocks) - 1}" + (f"%{cap}" if cap else "")
            arrays.append(self.sbatch("episodes", name, body, deps=deps, array=array,
                                      tasks=[f"{b.cell.name} starts {b.first}-{b.last}" for b in blocks],
                                      outputs=[[episode_file(a, b.cell, i) for i in range(b.first, b.last + 1)]
                                               for b in blocks]))
        body = [f"{self.env_line(shlex.quote(c.model))} bash scripts/run-cell.sh --finish {shlex.quote(a.data)} "
                f"{c.recon} {c.field} {c.planner}" for c in plan.cells]
        body.append(self.make_line(goal_targets))
        metrics = [os.path.join(a.data, "episodes", c.name, "metrics.h5") for c in plan.cells]
        self.sbatch("final", "final", body, deps=fields_job + list(train.values()) + arrays, outputs=[metrics])


# ---- following the jobs, and the report ------------------------------------------------------

def queued(ids):
    r = subprocess.run(["squeue", "-h", "-j", ",".join(ids), "-o", "%i %T"], capture_output=True, text=True)
    if r.returncode != 0:
        return []
    return [line.split() for line in r.stdout.splitlines() if line.strip()]


def wait(jobs, poll):
    ids = [j["id"] for j in jobs]
    last = None
    while True:
        q = queued(ids)
        if not q:
            return
        counts = {}
        for _, state in q:
            counts[state] = counts.get(state, 0) + 1
        line = ", ".join(f"{n} {s.lower()}" for s, n in sorted(counts.items()))
        if line != last:
            say(f"{line} ({time.strftime('%H:%M:%S')})")
            last = line
        time.sleep(poll)


def sacct_rows(ids):
    fmt = "JobID,JobName,State,ExitCode,Elapsed"
    for _ in range(10):  # slurmdbd may lag the controller by a moment
        r = subprocess.run(["sacct", "-X", "-P", "-n", "-j", ",".join(ids), f"--format={fmt}"],
                           capture_output=True, text=True)
        if r.returncode != 0:
            return None, r.stderr.strip() or r.stdout.strip()
        rows = [dict(zip(fmt.split(","), line.split("|"))) for line in r.stdout.splitlines() if line]
        if rows and not any(row["State"] in ("PENDING", "RUNNING", "COMPLETING") for row in rows):
            return rows, ""
        time.sleep(1)
    return rows, ""


def seconds(elapsed):
    days, _, hms = elapsed.rpartition("-")
    parts = [int(x) for x in hms.split(":")]
    while len(parts) < 3:
        parts.insert(0, 0)
    return (int(days) if days else 0) * 86400 + parts[0] * 3600 + parts[1] * 60 + parts[2]


def indices(spec):
    """Array task indices in sacct's JobID suffix: '7', '[3-5%2]', '[1,4-6]'."""
    spec = spec.strip("[]").split("%")[0]
    out = []
    for part in spec.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def finished(path):
    """An episode file in the parts, or already moved into its cell."""
    if os.path.exists(path):
        return True
    parts = os.sep + "parts" + os.sep
    return parts in path and os.path.exists(path.replace(parts, os.sep + "episodes" + os.sep, 1))


def report_from_disk(jobs):
    """Without accounting: a task whose output files are not all there did not complete."""
    bad = 0
    for j in jobs:
        for i, files in enumerate(j.get("outputs", [])):
            if all(finished(f) for f in files):
                continue
            bad += 1
            where = f" task {i} ({j['tasks'][i]})" if j["tasks"] else ""
            print(f"slurm: {j['name']}{where}: its outputs are missing ({files[0]}, ...)", file=sys.stderr)
    if bad:
        say("resubmit with the same command: only the blocks whose episodes are missing run again")
    else:
        say("every task's outputs are on disk")
    return 1 if bad else 0


def report(args, jobs, sub_dir):
    by_id = {j["id"]: j for j in jobs}
    rows, err = sacct_rows([j["id"] for j in jobs])
    bad, states, total = [], {}, 0
    if rows is None:
        say(f"sacct gave no summary ({err}); the report is from the files on disk")
        return report_from_disk(jobs)
    order = {j["id"]: n for n, j in enumerate(jobs)}

    def key(row):
        job_id, _, idx = row["JobID"].partition("_")
        first = indices(idx)[0] if idx else -1
        return order.get(job_id, len(order)), first

    rows.sort(key=key)
    print(f"{'job':<34} {'state':<22} {'exit':>5} {'elapsed':>9}")
    for row in rows:
        job_id, _, idx = row["JobID"].partition("_")
        j = by_id.get(job_id)
        if j is None:
            continue
        state = row["State"].split()[0]
        states[state] = states.get(state, 0) + 1
        total += seconds(row["Elapsed"])
        label = j["name"] + (f"[{idx}]" if idx else "")
        print(f"{label:<34} {row['State']:<22} {row['ExitCode']:>5} {row['Elapsed']:>9}")
        if state != "COMPLETED":
            for i in (indices(idx) if idx else [None]):
                what = j["tasks"][i] if i is not None and i < len(j["tasks"]) else ""
                log = j["log"].replace("%A", job_id).replace("%a", str(i)).replace("%j", job_id)
                if state == "CANCELLED" and seconds(row["Elapsed"]) == 0 and j.get("deps"):
                    what = what or "not run: a job it depends on did not complete"
                bad.append((j["name"], i, what, state, row["ExitCode"], log))
    summary = ", ".join(f"{n} {s}" for s, n in sorted(states.items()))
    say(f"{sum(states.values())} jobs and array tasks: {summary}; {total} s of task time")
    for name, i, what, state, code, log in bad:
        where = f" task {i}" if i is not None else ""
        tail = ""
        if os.path.exists(log):
            with open(log, errors="replace") as f:
                lines = [x.strip() for x in f if x.strip()]
            tail = f"; its log ends: {lines[-1]}" if lines else ""
        print(f"slurm: {name}{where}{' (' + what + ')' if what else ''}: {state} {code}; log {log}{tail}",
              file=sys.stderr)
    if bad:
        say("resubmit with the same command: only the blocks whose episodes are missing run again")
    return 0 if rows and not bad else 1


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
