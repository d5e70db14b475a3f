#!/usr/bin/python3
"""Draw a high-fidelity run: (1) the arena with one scan's points (at the true pose) and the field's
extent, (2) the four robots' true, odometry and localised tracks over the episode, with a zoom on
the localisation error over time. Drawn like the field figures: x (rows) downwards, y (columns) to
the right, in metres.

usage: plot-hifi.py EPISODE.h5 SCANLOG.h5 [-o OUT.png] [--scan I]
"""
import argparse
import sys

import numpy as np

from adfield_plot import open_checked, plt, save_atomic

try:
    import tomllib
except ImportError:  # Python < 3.11
    tomllib = None


def arena_polygons(text):
    """The outline and obstacles from the arena TOML stored in the scan log."""
    if tomllib is None:
        return [], []
    a = tomllib.loads(text)
    return np.array(a["outline"]), [np.array(o["points"]) for o in a.get("obstacle", [])]


def draw_arena(ax, outline, obstacles, extent):
    if len(outline):
        ax.plot(outline[:, 1], outline[:, 0], "k-", lw=1.5)
    for o in obstacles:
        ax.fill(o[:, 1], o[:, 0], color="0.6")
    ax.add_patch(plt.Rectangle((0, 0), extent[1], extent[0], fill=False, ls="--", ec="0.5", lw=0.8))
    ax.set_aspect("equal")
    ax.invert_yaxis()
    ax.set_xlabel("y (m, columns)")
    ax.set_ylabel("x (m, rows)")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("episode")
    ap.add_argument("scanlog")
    ap.add_argument("-o", "--out", default="hifi.png")
    ap.add_argument("--scan", type=int, default=-1, help="which scan to draw (default: the middle one)")
    args = ap.parse_args()
    ep = open_checked("plot-hifi", args.episode, "adfield.episode")
    log = open_checked("plot-hifi", args.scanlog, "adfield.scanlog")
    if "robots" not in ep:
        sys.exit(f"plot-hifi: {args.episode}: no robots group (not a diffdrive-sim episode)")
    g = ep["robots"]
    true, odo, loc = g["true_pose"][:], g["odometry_pose"][:], g["localized_pose"][:]
    cell = float(g.attrs["cell_m"])
    extent = ((ep.attrs["rows"] - 1) * cell, (ep.attrs["cols"] - 1) * cell)
    outline, obstacles = arena_polygons(log.attrs.get("arena", ""))

    n = log["time"].shape[0]
    i = args.scan if args.scan >= 0 else n // 2
    if i >= n:
        sys.exit(f"plot-hifi: --scan {i}: the log has {n} scans")
    r = log["ranges"][i].astype(float)
    amin, inc = float(log.attrs["angle_min"]), float(log.attrs["angle_increment"])
    ok = np.isfinite(r)
    ang = amin + inc * np.arange(r.size)
    px, py, pyaw = log["true_pose"][i]
    wx = px + r[ok] * np.cos(pyaw + ang[ok])
    wy = py + r[ok] * np.sin(pyaw + ang[ok])

    fig, axes = plt.subplots(1, 3, figsize=(18, 6), gridspec_kw={"width_ratios": [1, 1, 1.1]})
    ax = axes[0]
    draw_arena(ax, outline, obstacles, extent)
    ax.plot(wy, wx, ".", ms=2, color="tab:red", label=f"scan {i}: {ok.sum()} of {r.size} beams")
    ax.plot([py], [px], "o", color="tab:blue", label=f"robot {int(log['robot'][i])} (true pose)")
    ax.plot([py, py + 0.3 * np.sin(pyaw)], [px, px + 0.3 * np.cos(pyaw)], "-", color="tab:blue")
    ax.set_title(f"arena {log.attrs.get('arena_name', '')} and one LiDAR scan")
    ax.legend(loc="lower left", fontsize=8)

    ax = axes[1]
    draw_arena(ax, outline, obstacles, extent)
    for k in range(4):
        ax.plot(true[:, k, 1], true[:, k, 0], "-", color="k", lw=1.2, label="true" if k == 0 else None)
        ax.plot(odo[:, k, 1], odo[:, k, 0], "-", color="tab:orange", lw=0.8, label="odometry" if k == 0 else None)
        ax.plot(loc[:, k, 1], loc[:, k, 0], "--", color="tab:green", lw=0.8, label="ICP" if k == 0 else None)
    ax.set_title("the four robots' tracks")
    ax.legend(loc="lower left", fontsize=8)

    ax = axes[2]
    k = np.arange(true.shape[0])
    e_loc = np.hypot(loc[..., 0] - true[..., 0], loc[..., 1] - true[..., 1])
    e_odo = np.hypot(odo[..., 0] - true[..., 0], odo[..., 1] - true[..., 1])
    for j in range(4):
        ax.semilogy(k, np.maximum(e_odo[:, j], 1e-5), color="tab:orange", lw=0.8, label="odometry" if j == 0 else None)
        ax.semilogy(k, np.maximum(e_loc[:, j], 1e-5), color="tab:green", lw=0.8, label="ICP" if j == 0 else None)
    ax.axhline(0.02, color="0.5", ls=":", label="2 cm")
    ax.set_xlabel("step k")
    ax.set_ylabel("position error (m)")
    rms = np.sqrt(np.mean(e_loc**2))
    ax.set_title(f"position error per robot (ICP RMSE {1e3 * rms:.2f} mm, odometry {np.sqrt(np.mean(e_odo**2)):.2f} m)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_atomic(fig, args.out)


if __name__ == "__main__":
    main()
