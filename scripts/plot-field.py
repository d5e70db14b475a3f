#!/usr/bin/python3
"""Draw frames of an adfield field file side by side, one colour bar each, to PNG.

usage: plot-field.py FIELD.h5 [-o OUT.png] [--frames 0,150,300]
Row 0 is at the top (matplotlib's imshow default), as in the source's figures; x = rows, y = cols.
"""
import argparse
import os

from adfield_plot import open_checked, plt, save_atomic, show_frame


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("field")
    ap.add_argument("-o", "--out", help="output PNG (default: FIELD with .png)")
    ap.add_argument("--frames", default="0,150,300", help="comma-separated frame indices k (clamped to the file)")
    a = ap.parse_args()
    out = a.out or os.path.splitext(a.field)[0] + ".png"
    with open_checked("plot-field", a.field, "adfield.field") as f:
        z = f["z"]
        ts, dx = float(f.attrs["ts"]), float(f.attrs["dx"])
        name = f.attrs.get("name", "field")
        theta, v = float(f.attrs["theta"]), f.attrs["v"]
        ks = sorted({min(max(int(k), 0), z.shape[0] - 1) for k in a.frames.split(",")})
        fig, axes = plt.subplots(1, len(ks), figsize=(4.6 * len(ks), 4.2), squeeze=False)
        for ax, k in zip(axes[0], ks):
            show_frame(fig, ax, z[k], f"k = {k}  (t = {k * ts:g})")
        fig.suptitle(f"{name}: theta = {theta:g}, v = [{v[0]:g}, {v[1]:g}], dx = {dx:g}")
        fig.tight_layout()
    save_atomic(fig, out, dpi=100)


if __name__ == "__main__":
    main()
