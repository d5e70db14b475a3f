#!/usr/bin/python3
"""Draw an episode: true vs reconstructed field at three saved steps, with the centre's trajectory
and the view scope overlaid, and the mapping error e_M(k) (absolute and normalised).

usage: plot-episode.py EPISODE.h5 [-o OUT.png] [--field FIELD.h5]
The true field is read from the episode's field_path attribute unless --field is given.
"""
import argparse
import os
import sys

import matplotlib.patches as patches

from adfield_plot import open_checked, plt, save_atomic, show_frame


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("episode")
    ap.add_argument("-o", "--out")
    ap.add_argument("--field")
    a = ap.parse_args()
    out = a.out or os.path.splitext(a.episode)[0] + ".png"
    ep = open_checked("plot-episode", a.episode, "adfield.episode")
    fld = open_checked("plot-episode", a.field or ep.attrs["field_path"], "adfield.field")
    rk = ep["recon_k"][:]
    if len(rk) == 0:
        sys.exit(f"plot-episode: {a.episode}: no reconstructed frames saved (run episode-run with --save-every N)")
    picks = sorted({int(rk[0]), int(rk[len(rk) // 2]), int(rk[-1])})
    centre = ep["centre_cells"][:]
    h = int(ep.attrs["h_cells"])
    fig, axes = plt.subplots(2, len(picks) + 1, figsize=(4.4 * (len(picks) + 1), 8.2), squeeze=False)
    for j, k in enumerate(picks):
        i = list(rk).index(k)
        zt, zh = fld["z"][k], ep["recon"][i]
        vmax = max(zt.max(), zh.max())
        for row, (img, label) in enumerate(((zt, "true z"), (zh, "reconstructed"))):
            ax = axes[row][j]
            show_frame(fig, ax, img, f"{label}, k = {k}", vmin=0, vmax=vmax)
            ax.plot(centre[: k + 1, 1], centre[: k + 1, 0], "w-", lw=0.8)
            r, c = centre[k]
            ax.add_patch(patches.Rectangle((c - h - 0.5, r - h - 0.5), 2 * h + 1, 2 * h + 1, fill=False, ec="r", lw=1.2))
    ax = axes[0][-1]
    ax.plot(ep["k"][:], ep["e_map"][:], label="e_M(k)")
    ax.plot(ep["k"][:], ep["field_mass"][:], "--", label="sum |z| (z_hat = 0)")
    ax.set_xlabel("k")
    ax.set_ylabel("sum over cells")
    ax.legend()
    ax.set_title("mapping error")
    ax = axes[1][-1]
    ax.plot(ep["k"][:], ep["e_map_norm"][:])
    ax.set_xlabel("k")
    ax.set_ylabel("e_M / sum |z|")
    ax.set_title("normalised mapping error")
    fig.suptitle(f"{ep.attrs['planner']} on {ep.attrs['field_name']}, start {tuple(int(x) for x in ep.attrs['start'])}")
    fig.tight_layout()
    save_atomic(fig, out, dpi=90)


if __name__ == "__main__":
    main()
