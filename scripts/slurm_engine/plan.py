"""What to submit: the resources per kind of job, and the plan (make -q, the blocks on disk)."""
import concurrent.futures
import json
import os
import shutil
import subprocess
import tomllib
from dataclasses import dataclass, field

from .common import Block, die, episode_file, parts_dir, write

KINDS = ("fields", "train", "episodes", "final")
RESOURCE_FLAGS = {"partition": "--partition", "account": "--account", "time": "--time", "mem": "--mem",
                  "cpus": "--cpus-per-task"}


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


def run_stamp(args, cell):
    return {"starts": args.starts, "seed": args.seed, "model": cell.model}


def same_run(args, cell):
    """Whether the cell's parts were stamped by a run with these starts, seed and model."""
    try:
        with open(os.path.join(parts_dir(args, cell), "run.json")) as f:
            return json.load(f) == run_stamp(args, cell)
    except (OSError, ValueError):
        return False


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
        rebuilt = os.path.join(args.data, "fields", c.field + ".h5") in plan.fields or c.dep in plan.models
        stamped = same_run(args, c)
        newest = max((os.path.getmtime(p) for p in cell_inputs(args, c) if os.path.exists(p)), default=0)
        for first in range(0, args.starts, size):
            b = Block(c, first, min(first + size, args.starts) - 1)
            if rebuilt or not stamped or not block_done(args, c, b, newest):
                plan.blocks.append(b)
    return plan


def prepare_parts(args, plan, dry):
    """Clears the parts of a cell from another run (starts, seed, model) and stamps this run's."""
    for c in plan.cells:
        if dry or same_run(args, c):
            continue
        d = parts_dir(args, c)
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        write(os.path.join(d, "run.json"), json.dumps(run_stamp(args, c)))
