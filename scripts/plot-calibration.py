#!/usr/bin/python3
"""Draw the calibration of the smoother's uncertainty map, from the experiment graph's smoother
cells (DATA/episodes/smoother/FIELD/PLANNER), per planner, pooled over the fields:
- left: the share of interior cells whose true value lies within +-2 sd of the map (coverage2, at
  every step that has an uncertainty map), mean over the episodes, against the target band
  0.90-0.98 and the Gaussian 0.9545;
- right: nominal against empirical coverage at 1, 2 and 3 sd at the last step (coverage1..3;
  episode files written before those datasets existed are left out of this panel): a calibrated
  map lies on the diagonal, an overconfident one below it.

usage: plot-calibration.py EPISODES_DIR [-o OUT.png]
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
    ap.add_argument("-o", "--out", default="calibration.png")
    a = ap.parse_args()
    per = {}  # planner -> {k: [coverage]}
    final = {}  # planner -> [(coverage1, coverage2, coverage3) at the last step]
    for recon in ("smoother", "known"):
        for path in sorted(glob.glob(os.path.join(a.episodes, recon, "*", "*", "ep-*.h5"))):
            planner = path.split(os.sep)[-2] + ("" if recon == "smoother" else " (true theta, v)")
            f = open_checked("plot-calibration", path, "adfield.episode")
            if "coverage2" not in f:
                continue
            for k, c in zip(f["uncertainty_k"][:], f["coverage2"][:]):
                per.setdefault(planner, {}).setdefault(int(k), []).append(float(c))
            if "coverage1" in f and len(f["coverage1"]) > 0:
                final.setdefault(planner, []).append([float(f[f"coverage{j}"][-1]) for j in (1, 2, 3)])
    if not per:
        sys.exit(f"plot-calibration: {a.episodes}: no smoother episodes with an uncertainty map")
    fig, (ax, cal) = plt.subplots(1, 2, figsize=(12, 4.5), gridspec_kw={"width_ratios": [3, 2]})
    ax.axhspan(0.90, 0.98, color="grey", alpha=0.15, label="target 0.90-0.98")
    ax.axhline(0.9545, color="grey", lw=0.8, ls=":")
    names = [p for p in PLANNERS if p in per] + sorted(p for p in per if p not in PLANNERS)
    for p in names:
        ks = sorted(per[p])
        ax.plot(ks, [np.mean(per[p][k]) for k in ks], marker="o", label=f"{p} (n = {len(per[p][ks[-1]])})",
                ls="--" if "true" in p else "-")
    ax.set_xlabel("k")
    ax.set_ylabel("share of cells within +-2 sd (mean over episodes)")
    ax.set_title("calibration of the uncertainty map, all fields pooled")
    ax.legend(fontsize="small")
    nominal = [0.6827, 0.9545, 0.9973]  # a Gaussian's mass within 1, 2, 3 sd
    cal.plot([0.5, 1.0], [0.5, 1.0], color="grey", lw=0.8, ls=":", label="calibrated")
    for p in [p for p in names if p in final]:
        emp = np.mean(np.array(final[p]), axis=0)
        cal.plot(nominal, emp, marker="o", label=f"{p} (n = {len(final[p])})", ls="--" if "true" in p else "-")
    if not final:
        cal.text(0.75, 0.75, "no coverage1/coverage3 in these files\n(written before they were recorded)",
                 ha="center", va="center", fontsize="small")
    cal.set_xlim(0.5, 1.0)
    cal.set_ylim(0.3, 1.0)
    cal.set_xlabel("nominal coverage (1, 2, 3 sd)")
    cal.set_ylabel("empirical coverage at the last step")
    cal.set_title("calibration curve")
    cal.legend(fontsize="small")
    fig.tight_layout()
    save_atomic(fig, a.out, dpi=100)


if __name__ == "__main__":
    main()
