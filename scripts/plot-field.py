#!/usr/bin/python3
"""Draw frames of an adfield field file side by side, one colour bar each, to PNG.

usage: plot-field.py FIELD.h5 [-o OUT.png] [--frames 0,150,300]
Row 0 is at the top (matplotlib's imshow default), as in the source's figures; x = rows, y = cols.
"""
import argparse
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("field")
    ap.add_argument("-o", "--out", help="output PNG (default: FIELD with .png)")
    ap.add_argument("--frames", default="0,150,300", help="comma-separated frame indices k (clamped to the file)")
    a = ap.parse_args()
    out = a.out or os.path.splitext(a.field)[0] + ".png"
    try:
        f = h5py.File(a.field, "r")
    except OSError as e:
        sys.exit(f"plot-field: {a.field}: {e}")
    with f:
        if f.attrs.get("schema") != "adfield.field":
            sys.exit(f"plot-field: {a.field}: schema is {f.attrs.get('schema')!r}, expected 'adfield.field'")
        z = f["z"]
        ts, dx = float(f.attrs["ts"]), float(f.attrs["dx"])
        name = f.attrs.get("name", "field")
        theta, v = float(f.attrs["theta"]), f.attrs["v"]
        ks = sorted({min(max(int(k), 0), z.shape[0] - 1) for k in a.frames.split(",")})
        fig, axes = plt.subplots(1, len(ks), figsize=(4.6 * len(ks), 4.2), squeeze=False)
        for ax, k in zip(axes[0], ks):
            im = ax.imshow(z[k], cmap="viridis")
            ax.set_title(f"k = {k}  (t = {k * ts:g})")
            ax.set_xlabel("col (y)")
            ax.set_ylabel("row (x)")
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="z")
        fig.suptitle(f"{name}: theta = {theta:g}, v = [{v[0]:g}, {v[1]:g}], dx = {dx:g}")
        fig.tight_layout()
    tmp = out + ".tmp.png"
    fig.savefig(tmp, dpi=100)
    os.replace(tmp, out)


if __name__ == "__main__":
    main()
