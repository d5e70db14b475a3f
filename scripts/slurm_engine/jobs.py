"""The job scripts and their sbatch lines: fields, training, the episode arrays, the final job."""
import os
import shlex
import subprocess

from .common import die, episode_file, write
from .plan import Graph, resources

def script(lines):
    return "#!/usr/bin/env bash\nset -euo pipefail\nunset MAKEFLAGS MFLAGS MAKELEVEL\n" + "\n".join(lines) + "\n"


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
