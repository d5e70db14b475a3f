#!/usr/bin/python3
"""bench/field: lib/field's solver against a vectorised numpy implementation of the same scheme
(5-point Laplacian, central gradient, SSP-RK3, same sub-step rule), side by side.

usage: bench/field/compare.py [BENCH_FIELD_BINARY]
Prints per size: both median times, the ratio numpy/C++, ns per cell update, and the
relative difference of the two final fields' sums (they implement the same scheme).
"""
import subprocess
import sys
import time

import numpy as np

BIN = sys.argv[1] if len(sys.argv) > 1 else "build/bench/bench-field"


def blobs(rows, cols):
    r = np.arange(rows)[:, None]
    c = np.arange(cols)[None, :]
    z = np.zeros((rows, cols))
    for (br, bc) in ((0.3 * rows, 0.4 * cols), (0.7 * rows, 0.7 * cols)):
        sr, sc = 0.1 * rows, 0.14 * cols
        z += 20.9 * np.exp(-((r - br) ** 2 / (2 * sr * sr) + (c - bc) ** 2 / (2 * sc * sc)))
    z[0, :] = z[-1, :] = z[:, 0] = z[:, -1] = 0
    return z


def numpy_run(rows, cols, steps, theta=1.0, vx=0.6, vy=-0.8, dx=0.8, ts=0.1):
    rate = (8 * theta / dx**2) / 2.51 + (abs(vx) + abs(vy)) / dx / 1.73
    n = max(1, int(np.ceil(ts / (0.9 / rate))))
    h = ts / n
    d = theta / dx**2
    cN, cS, cW, cE, cC = d + vx / (2 * dx), d - vx / (2 * dx), d + vy / (2 * dx), d - vy / (2 * dx), -4 * d
    z = blobs(rows, cols)
    k = np.zeros_like(z)

    def L(u):
        k[1:-1, 1:-1] = (cN * u[:-2, 1:-1] + cS * u[2:, 1:-1] + cW * u[1:-1, :-2] + cE * u[1:-1, 2:]
                         + cC * u[1:-1, 1:-1])
        return k

    t0 = time.perf_counter()
    for _ in range(steps):
        for _ in range(n):
            u1 = z + h * L(z)
            u2 = 0.75 * z + 0.25 * (u1 + h * L(u1))
            z = z / 3 + 2 / 3 * (u2 + h * L(u2))
    return time.perf_counter() - t0, n, z.sum()


def main():
    print(f"{'grid':>11} {'steps':>5} {'sub':>3} {'numpy s':>9} {'C++ s':>9} {'ratio':>7} {'ns/cell-update':>15} {'sum rel diff':>12}")
    for rows, cols, steps, reps in ((100, 100, 300, 7), (1000, 1000, 50, 3)):
        np_times = []
        for _ in range(reps if rows <= 100 else 1):
            t, n, s_np = numpy_run(rows, cols, steps)
            np_times.append(t)
        t_np = float(np.median(np_times))
        out = subprocess.run([BIN, str(rows), str(cols), str(steps), str(reps)], check=True, capture_output=True, text=True)
        _, _, _, sub, t_cpp, s_cpp = out.stdout.split()
        t_cpp = float(t_cpp)
        ns = t_cpp / (rows * cols * steps * int(sub)) * 1e9
        print(f"{rows:>5}x{cols:<5} {steps:>5} {sub:>3} {t_np:9.4f} {t_cpp:9.4f} {t_np / t_cpp:6.1f}x {ns:15.2f} "
              f"{abs(float(s_cpp) - s_np) / abs(s_np):12.1e}")
    print("(medians; ratio = numpy time / C++ time; a cell update is one sub-step of one cell, 3 RK stages)")


if __name__ == "__main__":
    main()
