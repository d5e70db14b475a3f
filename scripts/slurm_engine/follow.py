"""Following the jobs (squeue) and the report (sacct, or the files on disk without it)."""
import os
import subprocess
import sys
import time

from .common import say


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


def uncovered(jobs, rows):
    """(job, task index) pairs of array tasks that no sacct row stands for yet."""
    seen = {}
    for row in rows:
        job_id, _, idx = row["JobID"].partition("_")
        seen.setdefault(job_id, set()).update(indices(idx) if idx else [None])
    out = []
    for j in jobs:
        got = seen.get(j["id"], set())
        if None in got:  # one row for the whole job (or an array whose tasks ended together)
            continue
        want = list(range(len(j["tasks"]))) if j["tasks"] else [None]
        out += [(j, i) for i in want if i not in got]
    return out


def sacct_rows(jobs, tries=30):
    """sacct's rows for the jobs once none is pending and every array task has one.

    slurmdbd lags the controller: seen in CI, a task that had failed was missing from sacct's rows
    while its siblings were already there, so the absence of PENDING rows alone does not mean
    the accounting is complete."""
    fmt = "JobID,JobName,State,ExitCode,Elapsed"
    ids = [j["id"] for j in jobs]
    rows = []
    for _ in range(tries):
        r = subprocess.run(["sacct", "-X", "-P", "-n", "-j", ",".join(ids), f"--format={fmt}"],
                           capture_output=True, text=True)
        if r.returncode != 0:
            return None, r.stderr.strip() or r.stdout.strip()
        rows = [dict(zip(fmt.split(","), line.split("|"))) for line in r.stdout.splitlines() if line]
        done = not any(row["State"] in ("PENDING", "RUNNING", "COMPLETING") for row in rows)
        if rows and done and not uncovered(jobs, rows):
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


def outputs_on_disk(j, i):
    """Whether task i of job j (i None: the job itself) has every output file on disk."""
    n = i if i is not None else 0
    outs = j.get("outputs", [])
    files = outs[n] if n < len(outs) else []
    return bool(files) and all(finished(f) for f in files)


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


def report(args, jobs, sub_dir, tries=30):
    by_id = {j["id"]: j for j in jobs}
    rows, err = sacct_rows(jobs, tries)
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
            # An array whose tasks all ended before they were split gets one row without an index
            # (seen: four tasks failing at once as "24 FAILED"): it stands for every task.
            every = list(range(len(j["tasks"]))) if j["tasks"] else [None]
            for i in (indices(idx) if idx else every):
                what = j["tasks"][i] if i is not None and i < len(j["tasks"]) else ""
                log = j["log"].replace("%A", job_id).replace("%a", str(i)).replace("%j", job_id)
                if state == "CANCELLED" and seconds(row["Elapsed"]) == 0 and j.get("deps"):
                    what = what or "not run: a job it depends on did not complete"
                # A task cancelled while Slurm was still launching it can miss the signal and run to
                # its end (seen in CI): then nothing of it runs again, and the report says so.
                on_disk = i is not None and outputs_on_disk(j, i)
                bad.append((j["name"], i, what, state, row["ExitCode"], log, on_disk))
    for j, i in uncovered(jobs, rows):
        # Still not in the accounting after sacct_rows' wait: the files on disk decide.
        if outputs_on_disk(j, i):
            continue
        what = j["tasks"][i] if i is not None and i < len(j["tasks"]) else ""
        log = j["log"].replace("%A", j["id"]).replace("%a", str(i)).replace("%j", j["id"])
        bad.append((j["name"], i, what, "NOT IN SACCT", "-", log, False))
    summary = ", ".join(f"{n} {s}" for s, n in sorted(states.items()))
    say(f"{sum(states.values())} jobs and array tasks: {summary}; {total} s of task time")
    for name, i, what, state, code, log, on_disk in bad:
        where = f" task {i}" if i is not None else ""
        tail = ""
        if os.path.exists(log):
            with open(log, errors="replace") as f:
                lines = [x.strip() for x in f if x.strip()]
            tail = f"; its log ends: {lines[-1]}" if lines else ""
        done = ", but its outputs are all on disk (none of it runs again)" if on_disk else ""
        print(f"slurm: {name}{where}{' (' + what + ')' if what else ''}: {state} {code}{done}; log {log}{tail}",
              file=sys.stderr)
    if bad:
        say("resubmit with the same command: only the blocks whose episodes are missing run again")
    return 0 if rows and not bad else 1
