#!/usr/bin/python3
"""Draw a dqn-train training log: episode return (raw and moving mean) against environment
steps, with epsilon, and the loss (the source's Fig. 10-12).

usage: plot-training.py LOG.h5 [-o OUT.png] [--window 50]
"""
import argparse
import os

import numpy as np

from adfield_plot import open_checked, plt, save_atomic


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("log")
    ap.add_argument("-o", "--out")
    ap.add_argument("--window", type=int, default=50, help="episodes in the moving mean")
    a = ap.parse_args()
    out = a.out or os.path.splitext(a.log)[0] + ".png"
    f = open_checked("plot-training", a.log, "adfield.trainlog")
    steps, ret, eps = f["episode_end_step"][:], f["episode_return"][:], f["episode_eps"][:]
    fig, (ax, axl) = plt.subplots(1, 2, figsize=(12, 4.2))
    ax.plot(steps, ret, ".", ms=2, alpha=0.3, label="episode return")
    if len(ret) >= a.window:
        mean = np.convolve(ret, np.ones(a.window) / a.window, mode="valid")
        ax.plot(steps[a.window - 1:], mean, "-", label=f"mean of {a.window}")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("return")
    ax.legend(loc="lower right")
    ax2 = ax.twinx()
    ax2.plot(steps, eps, "k--", lw=0.8)
    ax2.set_ylabel("epsilon")
    ax.set_title(f"training ({float(f.attrs['train_seconds']):.0f} s)")
    axl.plot(f["loss_step"][:], f["loss"][:], lw=0.6)
    axl.set_yscale("log")
    axl.set_xlabel("environment steps")
    axl.set_ylabel("loss (scaled rewards)")
    axl.set_title("loss")
    fig.tight_layout()
    save_atomic(fig, out, dpi=100)


if __name__ == "__main__":
    main()
