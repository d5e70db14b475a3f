#!/usr/bin/python3
"""Draw the mean mapping error over many episodes with its min-max band, one curve per metrics
file (recon-eval --out-h5), e.g. one per planner.

usage: plot-errors.py METRICS.h5 [METRICS.h5 ...] [-o OUT.png] [--norm] [--labels A,B,...]
                      [--title TEXT] [--no-band] [--dash-second-half]
"""
import argparse
import os
import sys

from adfield_plot import open_checked, plt, save_atomic


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("metrics", nargs="+")
    ap.add_argument("-o", "--out", default="errors.png")
    ap.add_argument("--norm", action="store_true", help="plot e_M / sum|z| instead of e_M")
    ap.add_argument("--labels", help="comma-separated curve labels, one per file (default: the file names)")
    ap.add_argument("--title", default="mapping error: mean and min-max over episodes")
    ap.add_argument("--no-band", action="store_true", help="means only, no min-max band")
    ap.add_argument("--dash-second-half", action="store_true",
                    help="the second half of the files dashed, in the colours of the first half (e.g. insert "
                         "against smoother for the same planners)")
    a = ap.parse_args()
    labels = a.labels.split(",") if a.labels else None
    if labels is not None and len(labels) != len(a.metrics):
        sys.exit(f"plot-errors: --labels has {len(labels)} labels for {len(a.metrics)} files")
    if a.dash_second_half and len(a.metrics) % 2:
        sys.exit("plot-errors: --dash-second-half needs an even number of files")
    key = "e_map_norm" if a.norm else "e_map"
    fig, ax = plt.subplots(figsize=(7, 4.5))
    half = len(a.metrics) // 2
    colours = []
    for i, path in enumerate(a.metrics):
        f = open_checked("plot-errors", path, "adfield.metrics")
        k = f["k"][:]
        name = labels[i] if labels else os.path.splitext(os.path.basename(path))[0]
        style = {}
        if a.dash_second_half and i >= half:
            style = {"color": colours[i - half], "ls": "--"}
        line, = ax.plot(k, f[key + "_mean"][:], label=f"{name} (n = {int(f.attrs['episodes'])})", **style)
        colours.append(line.get_color())
        if not a.no_band:
            ax.fill_between(k, f[key + "_min"][:], f[key + "_max"][:], color=line.get_color(), alpha=0.2)
    ax.set_xlabel("k")
    ax.set_ylabel("e_M / sum |z|" if a.norm else "e_M = sum |z - z_hat|")
    if a.norm:
        ax.axhline(1.0, color="grey", lw=0.6, ls=":")  # the empty map's error
    ax.set_title(a.title)
    ax.legend(fontsize="small", ncol=2 if len(a.metrics) > 5 else 1)
    fig.tight_layout()
    save_atomic(fig, a.out, dpi=100)


if __name__ == "__main__":
    main()
