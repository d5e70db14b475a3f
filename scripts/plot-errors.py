#!/usr/bin/python3
"""Draw the mean mapping error over many episodes with its min-max band, one curve per metrics
file (recon-eval --out-h5), e.g. one per planner.

usage: plot-errors.py METRICS.h5 [METRICS.h5 ...] [-o OUT.png] [--norm]
"""
import argparse
import os

from adfield_plot import open_checked, plt, save_atomic


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("metrics", nargs="+")
    ap.add_argument("-o", "--out", default="errors.png")
    ap.add_argument("--norm", action="store_true", help="plot e_M / sum|z| instead of e_M")
    a = ap.parse_args()
    key = "e_map_norm" if a.norm else "e_map"
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for path in a.metrics:
        f = open_checked("plot-errors", path, "adfield.metrics")
        k = f["k"][:]
        label = f"{os.path.splitext(os.path.basename(path))[0]} (n = {int(f.attrs['episodes'])})"
        line, = ax.plot(k, f[key + "_mean"][:], label=label)
        ax.fill_between(k, f[key + "_min"][:], f[key + "_max"][:], color=line.get_color(), alpha=0.2)
    ax.set_xlabel("k")
    ax.set_ylabel("e_M / sum |z|" if a.norm else "e_M = sum |z - z_hat|")
    ax.set_title("mapping error: mean and min-max over episodes")
    ax.legend()
    fig.tight_layout()
    save_atomic(fig, a.out, dpi=100)


if __name__ == "__main__":
    main()
