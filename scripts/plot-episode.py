#!/usr/bin/python3
"""Draw an episode: true vs reconstructed field at three saved steps, with the centre's trajectory
(coloured by the planner's mode: control, identification, transit), the detections, the
destinations and their candidates, and the view scope overlaid; the mapping error e_M(k) (absolute
and normalised); and the identified theta and v over k against the true values.

usage: plot-episode.py EPISODE.h5 [-o OUT.png] [--field FIELD.h5]
The true field is read from the episode's field_path attribute unless --field is given.
"""
import argparse
import os
import sys

import matplotlib.patches as patches

from adfield_plot import open_checked, plt, save_atomic, show_frame


MODE_STYLE = {0: ("w", "-"), 1: ("orange", "-"), 2: ("red", "--")}  # control, identify, transit


def draw_track(ax, centre, mode, k):
    """The centre's path up to step k, one segment per step in its mode's colour."""
    if mode is None:
        ax.plot(centre[: k + 1, 1], centre[: k + 1, 0], "w-", lw=0.8)
        return
    start = 0
    for i in range(1, k + 1):
        if i == k or mode[i] != mode[start]:
            colour, ls = MODE_STYLE.get(int(mode[start]), ("w", "-"))
            ax.plot(centre[start : i + 1, 1], centre[start : i + 1, 0], color=colour, ls=ls, lw=1.0)
            start = i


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
    ncol = len(picks) + 1
    fig = plt.figure(figsize=(4.4 * ncol, 11.5))
    grid = fig.add_gridspec(3, ncol, height_ratios=[1, 1, 0.6])
    axes = [[fig.add_subplot(grid[r, j]) for j in range(ncol)] for r in range(2)]
    mode = ep["mode"][:] if "mode" in ep else None
    detections = ep["detections"][:] if "detections" in ep else []
    dest_k = ep["destination_k"][:] if "destination_k" in ep else []
    for j, k in enumerate(picks):
        i = list(rk).index(k)
        zt, zh = fld["z"][k], ep["recon"][i]
        vmax = max(zt.max(), zh.max())
        for row, (img, label) in enumerate(((zt, "true z"), (zh, "reconstructed"))):
            ax = axes[row][j]
            show_frame(fig, ax, img, f"{label}, k = {k}", vmin=0, vmax=vmax)
            draw_track(ax, centre, mode, k)
            for d in detections:
                if d <= k:
                    ax.plot(centre[d, 1], centre[d, 0], "o", mfc="none", mec="orange", ms=8)
            for i_d, kd in enumerate(dest_k):
                if kd <= k:
                    lo, hi = ep["destination_offsets"][i_d], ep["destination_offsets"][i_d + 1]
                    cand = ep["destination_candidates"][lo:hi]
                    if kd == max(x for x in dest_k if x <= k):
                        ax.plot(cand[:, 1], cand[:, 0], ".", color="pink", ms=3)
                    dc = ep["destination_cells"][i_d]
                    ax.plot(dc[1], dc[0], "*", color="red", ms=10)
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
    ax = fig.add_subplot(grid[2, :])
    k_all = ep["k"][:]
    tv = ep.attrs["field_v"]
    ax.plot(k_all, ep["v_used"][:, 0], "C0-", label="vx used")
    ax.plot(k_all, ep["v_used"][:, 1], "C1-", label="vy used")
    ax.plot(k_all, ep["theta_used"][:], "C2-", label="theta used")
    for val, col in ((tv[0], "C0"), (tv[1], "C1"), (ep.attrs["field_theta"], "C2")):
        ax.axhline(val, color=col, ls=":", lw=1)
    if "ident_method" in ep:
        acc = ep["ident_accepted"][:] == 1
        kk = ep["ident_k"][:]
        ax.plot(kk[acc], ep["ident_v"][:, 0][acc], "C0.", ms=4)
        ax.plot(kk[acc], ep["ident_v"][:, 1][acc], "C1.", ms=4)
    ax.set_xlabel("k")
    ax.set_title("identification (dotted: true values; dots: accepted window estimates of any estimator)")
    ax.legend(loc="upper right", ncol=3)
    hifi = " (high fidelity: diffdrive-sim, localised positions)" if ep.attrs.get("tool") == "diffdrive-sim" else ""
    fig.suptitle(f"{ep.attrs['planner']} on {ep.attrs['field_name']}, start {tuple(int(x) for x in ep.attrs['start'])}{hifi}")
    fig.tight_layout()
    save_atomic(fig, out, dpi=90)


if __name__ == "__main__":
    main()
