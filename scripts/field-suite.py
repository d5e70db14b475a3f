#!/usr/bin/env python3
"""Draws a suite of adfield-gen field configs from one stated distribution, seeded and reproducible.

    scripts/field-suite.py SUITE [--count N] [--seed S] -o DIR

SUITE names the suite (its files are DIR/SUITE-01.toml ...); the two fixed suites are
configs/suite/tune (seed 101: for choosing defaults and training) and configs/suite/test (seed 202:
only ever evaluated), 20 fields each, made by `make suite-configs`. The same suite, count and seed
give the same bytes (tests/suite/check.sh compares the committed files with a fresh draw).

The distribution (docs/experiments.md, "Field suites"), on the repository fields' grid (100 x 100
cells of 0.8, ts 0.1, 300 steps):
  theta      uniform in [0.3, 2.5]                 (length^2 / time)
  |v|        uniform in [0.2, 1.2], heading uniform in [0, 2 pi)
  blobs      1 to 5, each: centre row and column uniform in [15, 85] cells, amplitude uniform in
             [12, 30], sigma_row and sigma_col uniform in [6, 16] cells
Degenerate draws are redrawn (the whole field), and the count of redraws is printed:
  - the plume leaves the grid: the amplitude-weighted centre of the blobs, carried by v over the
    episode (300 steps x 0.1 = 30 time units, up to 45 cells), ends outside [12, 88] in a row or
    column;
  - two blobs nearly on top of each other (centres closer than 8 cells): one blob in effect, so the
    blob count would lie.
Uses only the standard library's generator (random.Random(seed)), so that Python's version cannot
change a suite.
"""
import argparse
import math
import os
import random
import sys
import tempfile

GRID = dict(rows=100, cols=100, dx=0.8, ts=0.1, steps=300)
THETA = (0.3, 2.5)
SPEED = (0.2, 1.2)
BLOBS = (1, 5)
CENTRE = (15.0, 85.0)
AMPLITUDE = (12.0, 30.0)
SIGMA = (6.0, 16.0)
KEEP_IN = (12.0, 88.0)  # cells: where the drifted centre must end
MIN_SEPARATION = 8.0  # cells between blob centres


def draw(rng):
    theta = rng.uniform(*THETA)
    speed, heading = rng.uniform(*SPEED), rng.uniform(0.0, 2 * math.pi)
    v = (speed * math.cos(heading), speed * math.sin(heading))
    blobs = []
    for _ in range(rng.randint(*BLOBS)):
        blobs.append(dict(row=rng.uniform(*CENTRE), col=rng.uniform(*CENTRE), amplitude=rng.uniform(*AMPLITUDE),
                          sigma_row=rng.uniform(*SIGMA), sigma_col=rng.uniform(*SIGMA)))
    return theta, v, blobs


def degenerate(v, blobs):
    """The reason the draw is degenerate, or None."""
    mass = sum(b["amplitude"] * b["sigma_row"] * b["sigma_col"] for b in blobs)
    row = sum(b["row"] * b["amplitude"] * b["sigma_row"] * b["sigma_col"] for b in blobs) / mass
    col = sum(b["col"] * b["amplitude"] * b["sigma_row"] * b["sigma_col"] for b in blobs) / mass
    drift = GRID["ts"] * GRID["steps"] / GRID["dx"]  # cells per unit of v over the episode
    end = (row + v[0] * drift, col + v[1] * drift)  # x along the rows, y along the columns
    if not all(KEEP_IN[0] <= e <= KEEP_IN[1] for e in end):
        return "leaves the grid"
    for i, a in enumerate(blobs):
        for b in blobs[i + 1:]:
            if math.hypot(a["row"] - b["row"], a["col"] - b["col"]) < MIN_SEPARATION:
                return "blobs merge"
    return None


def toml_text(name, seed, theta, v, blobs):
    lines = [
        f"# {name}: drawn by scripts/field-suite.py (seed {seed}); the distribution is docs/experiments.md's.",
        f'name = "{name}"',
        "",
        "[grid]",
        f"rows = {GRID['rows']}",
        f"cols = {GRID['cols']}",
        f"dx = {GRID['dx']}",
        "",
        "[time]",
        f"ts = {GRID['ts']}",
        f"steps = {GRID['steps']}",
        "",
        "[physics]",
        f"theta = {theta:.4f}",
        f"v = [{v[0]:.4f}, {v[1]:.4f}]",
    ]
    for b in blobs:
        lines += ["", "[[blob]]"] + [f"{k} = {b[k]:.2f}" for k in ("row", "col", "amplitude", "sigma_row", "sigma_col")]
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("suite", help="the suite's name: its files are DIR/SUITE-01.toml ...")
    ap.add_argument("--count", type=int, default=20, help="fields in the suite (default 20)")
    ap.add_argument("--seed", type=int, required=True, help="the suite's seed (tune: 101, test: 202)")
    ap.add_argument("-o", "--out", required=True, help="output directory (created)")
    a = ap.parse_args()
    if a.count < 1 or a.count > 99:
        sys.exit(f"field-suite: --count must be in 1..99 (got {a.count})")
    os.makedirs(a.out, exist_ok=True)
    rng = random.Random(a.seed)
    redrawn = {}
    for i in range(1, a.count + 1):
        while True:
            theta, v, blobs = draw(rng)
            why = degenerate(v, blobs)
            if why is None:
                break
            redrawn[why] = redrawn.get(why, 0) + 1
        name = f"{a.suite}-{i:02d}"
        path = os.path.join(a.out, name + ".toml")
        fd, tmp = tempfile.mkstemp(dir=a.out, prefix="." + name)
        with os.fdopen(fd, "w") as f:
            f.write(toml_text(name, a.seed, theta, v, blobs))
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)  # atomic: a killed run leaves no half file
    what = ", ".join(f"{n} {w}" for w, n in sorted(redrawn.items())) or "none"
    print(f"field-suite: {a.count} fields in {a.out} (seed {a.seed}); redrawn: {what}", file=sys.stderr)


if __name__ == "__main__":
    main()
