#!/usr/bin/python3
"""Draw an episode: true vs reconstructed field at three saved steps, with the centre's trajectory
and the view scope overlaid, and the mapping error e_M(k) (absolute and normalised).

usage: plot-episode.py EPISODE.h5 [-o OUT.png] [--field FIELD.h5]
The true field is read from the episode's field_path attribute unless --field is given.
"""
import argparse
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.patches as patches  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("episode")
    ap.add_argument("-o", "--out")
    ap.add_argument("--field")
    a = ap.parse_args()
    out = a.out or os.path.splitext(a.episode)[0] + ".png"
    try:
        ep = h5py.File(a.episode, "r")
    except OSError as e:
        sys.exit(f"plot-episode: {a.episode}: {e}")
    if ep.attrs.get("schema") != "adfield.episode":
        sys.exit(f"plot-episode: {a.episode}: schema is {ep.attrs.get('schema')!r}, expected 'adfield.episode'")
    field_path = a.field or ep.attrs["field_path"]
    try:
        fld = h5py.File(field_path, "r")
    except OSError as e:
        sys.exit(f"plot-episode: {field_path}: {e} (give --field)")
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
            im = ax.imshow(img, cmap="viridis", vmin=0, vmax=vmax)
            ax.plot(centre[: k + 1, 1], centre[: k + 1, 0], "w-", lw=0.8)
            r, c = centre[k]
            ax.add_patch(patches.Rectangle((c - h - 0.5, r - h - 0.5), 2 * h + 1, 2 * h + 1, fill=False, ec="r", lw=1.2))
            ax.set_title(f"{label}, k = {k}")
            ax.set_xlabel("col (y)")
            ax.set_ylabel("row (x)")
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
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
    tmp = out + ".tmp.png"
    fig.savefig(tmp, dpi=90)
    os.replace(tmp, out)


if __name__ == "__main__":
    main()
