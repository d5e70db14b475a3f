#!/usr/bin/python3
"""Draw the identification errors per planner: |v_hat - v| and |theta_hat - theta| / theta of each
episode's final estimate (never identified counts as v = 0, theta = 0, as recon-eval scores it),
pooled over the fields, for every reconstruction, from the experiment graph's cells
(DATA/episodes/RECON/FIELD/PLANNER/metrics.h5).

usage: plot-ident.py EPISODES_DIR [-o OUT.png]
"""
import argparse
import glob
import os
import sys

import numpy as np

from adfield_plot import PLANNERS, open_checked, plt, save_atomic


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("episodes")
    ap.add_argument("-o", "--out", default="identification.png")
    a = ap.parse_args()
    cells = sorted(glob.glob(os.path.join(a.episodes, "*", "*", "*", "metrics.h5")))
    if not cells:
        sys.exit(f"plot-ident: {a.episodes}: no cells (RECON/FIELD/PLANNER/metrics.h5)")
    data = {}  # (recon, planner) -> (v_err list, theta_err list)
    for path in cells:
        recon, _field, planner = path.split(os.sep)[-4:-1]
        f = open_checked("plot-ident", path, "adfield.metrics")
        v, t = data.setdefault((recon, planner), ([], []))
        v.extend(f["v_err"][:])
        t.extend(f["theta_err"][:])
    recons = sorted({r for r, _ in data}, key=lambda r: ["smoother", "insert", "known"].index(r)
                    if r in ("smoother", "insert", "known") else 9)
    planners = [p for p in PLANNERS if any((r, p) in data for r in recons)]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    width = 0.8 / len(recons)
    for ax, which, tol, name in ((axes[0], 0, 0.05, "|v_hat - v|"), (axes[1], 1, 0.10, "|theta_hat - theta| / theta")):
        for j, r in enumerate(recons):
            xs, vals = [], []
            for i, p in enumerate(planners):
                if (r, p) in data:
                    xs.append(i + (j - (len(recons) - 1) / 2) * width)
                    vals.append(np.maximum(np.asarray(data[(r, p)][which]), 1e-4))
            bp = ax.boxplot(vals, positions=xs, widths=width * 0.9, patch_artist=True, manage_ticks=False)
            for box in bp["boxes"]:
                box.set_facecolor(f"C{j}")
                box.set_alpha(0.5)
            ax.plot([], [], color=f"C{j}", lw=6, alpha=0.5, label=r)
        ax.axhline(tol, color="k", lw=0.8, ls="--", label=f"{tol:g}")
        ax.set_yscale("log")
        ax.set_xticks(range(len(planners)))
        ax.set_xticklabels(planners)
        ax.set_ylabel(name + " (final; floor 1e-4)")
        ax.legend(fontsize="small")
    fig.suptitle("identification error of the final estimate per planner, all fields pooled")
    fig.tight_layout()
    save_atomic(fig, a.out, dpi=100)


if __name__ == "__main__":
    main()
