#!/usr/bin/python3
"""Compare the two reconstructions of one start: true field, insert (the source's), smoother and
the smoother's uncertainty (posterior standard deviation) side by side at the smoother's
uncertainty steps (three of them), with the centre's trajectory so far.

usage: plot-recon.py INSERT.h5 SMOOTHER.h5 [-o OUT.png] [--field FIELD.h5]
Both files must come from the same field and start (episode-run with --recon insert and
--recon smoother, the same --seed); the true field is read from field_path unless --field.
"""
import argparse
import os
import sys

import numpy as np

from adfield_plot import open_checked, plt, save_atomic, show_frame


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("insert")
    ap.add_argument("smoother")
    ap.add_argument("-o", "--out")
    ap.add_argument("--field")
    a = ap.parse_args()
    out = a.out or os.path.splitext(a.smoother)[0] + "-recon.png"
    ins = open_checked("plot-recon", a.insert, "adfield.episode")
    smo = open_checked("plot-recon", a.smoother, "adfield.episode")
    if smo.attrs.get("recon") != "smoother" or ins.attrs.get("recon", "insert") != "insert":
        sys.exit("plot-recon: give an insert episode file, then a smoother one (attribute 'recon')")
    if list(ins.attrs["start"]) != list(smo.attrs["start"]) or ins.attrs["field_id"] != smo.attrs["field_id"]:
        sys.exit("plot-recon: the two episodes differ in start or field")
    fld = open_checked("plot-recon", a.field or smo.attrs["field_path"], "adfield.field")
    uk = list(smo["uncertainty_k"][:])
    if not uk:
        sys.exit(f"plot-recon: {a.smoother}: no uncertainty maps")
    picks = [k for k in uk if k > 0][-3:] or uk[-1:]
    rk_i, rk_s = list(ins["recon_k"][:]), list(smo["recon_k"][:])
    centre = smo["centre_cells"][:]
    fig, axes = plt.subplots(len(picks), 4, figsize=(17, 4.0 * len(picks)), squeeze=False)
    for row, k in enumerate(picks):
        if k not in rk_i or k not in rk_s:
            sys.exit(f"plot-recon: step {k} is not among both files' saved frames (use the same --save-every)")
        zt = fld["z"][k]
        zi = ins["recon"][rk_i.index(k)]
        zs = smo["recon"][rk_s.index(k)]
        sd = smo["uncertainty"][uk.index(k)]
        mass = np.abs(zt).sum()
        vmax = max(zt.max(), zi.max(), zs.max())
        panels = (
            (zt, f"true z, k = {k}"),
            (zi, f"insert, e_M/sum|z| = {np.abs(zt - zi).sum() / mass:.3f}"),
            (zs, f"smoother, e_M/sum|z| = {np.abs(zt - zs).sum() / mass:.3f}"),
        )
        for j, (img, title) in enumerate(panels):
            show_frame(fig, axes[row][j], img, title, vmin=0, vmax=vmax)
        inside = np.abs(zt - zs)[1:-1, 1:-1] <= 2 * sd[1:-1, 1:-1]
        show_frame(fig, axes[row][3], sd, f"smoother sd ({100 * inside.mean():.0f} % within 2 sd)", cmap="magma")
        for ax in axes[row]:
            ax.plot(centre[: k + 1, 1], centre[: k + 1, 0], "w-", lw=0.8)
    fig.suptitle(f"{smo.attrs['planner']} on {smo.attrs['field_name']}, start "
                 f"{tuple(int(x) for x in smo.attrs['start'])}: insert against smoother")
    fig.tight_layout()
    save_atomic(fig, out, dpi=80)


if __name__ == "__main__":
    main()
