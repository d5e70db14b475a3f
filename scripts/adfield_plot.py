"""Helpers shared by the plot scripts: checked opening of adfield HDF5 files, one frame with its
colour bar (row 0 at the top, x = rows, y = columns), and atomic PNG output."""
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402,F401  (re-exported for the scripts)


# The planners in the order the figures list them.
PLANNERS = ["dqn", "dqn-only", "lawnmower", "gradient", "random"]


def open_checked(tool, path, schema):
    """Opens an HDF5 file and checks its root schema attribute; exits with a one-line error."""
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        sys.exit(f"{tool}: {path}: {e}")
    if f.attrs.get("schema") != schema:
        sys.exit(f"{tool}: {path}: schema is {f.attrs.get('schema')!r}, expected {schema!r}")
    return f


def show_frame(fig, ax, img, title, **imshow_kw):
    """Draws a [row][col] frame with row 0 at the top and its own colour bar."""
    imshow_kw.setdefault("cmap", "viridis")
    im = ax.imshow(img, **imshow_kw)
    ax.set_title(title)
    ax.set_xlabel("col (y)")
    ax.set_ylabel("row (x)")
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    return im


def save_atomic(fig, out, dpi=100):
    """Saves to a temporary file beside out and renames it, so a failed run leaves no half PNG."""
    tmp = out + ".tmp.png"
    fig.savefig(tmp, dpi=dpi)
    os.replace(tmp, out)
