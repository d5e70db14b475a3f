#!/usr/bin/python3
"""bench/dqn: the full DQN update of dqn-train (C++, LibTorch) against the same loop in PyTorch
from Python (Debian python3-torch, the same libtorch), side by side.

One update = sample a batch of 64 from the replay buffer, one action-selection forward, the
target forward on the next states, MSE loss, backward, Adam step; network 3-512-512-512-9 with
dropout 0.1 (the thesis preset). Prints updates/s for both and the ratio, per thread count.

usage: bench/dqn/compare.py [BENCH_DQN_BINARY] [UPDATES]
"""
import os
import subprocess
import sys
import time

import numpy as np
import torch

BIN = sys.argv[1] if len(sys.argv) > 1 else "build/bench/bench-dqn"
N = int(sys.argv[2]) if len(sys.argv) > 2 else 200


def python_rate(threads, n):
    torch.set_num_threads(threads)
    torch.manual_seed(1)

    def make():
        return torch.nn.Sequential(
            torch.nn.Linear(3, 512), torch.nn.ReLU(), torch.nn.Dropout(0.1),
            torch.nn.Linear(512, 512), torch.nn.ReLU(), torch.nn.Dropout(0.1),
            torch.nn.Linear(512, 512), torch.nn.ReLU(), torch.nn.Dropout(0.1),
            torch.nn.Linear(512, 9))

    net, target = make(), make()
    target.load_state_dict(net.state_dict())
    opt = torch.optim.Adam(net.parameters(), lr=1e-4)
    rng = np.random.default_rng(1)
    R = 200000
    obs = rng.standard_normal((R, 3)).astype(np.float32)
    nxt = rng.standard_normal((R, 3)).astype(np.float32)
    act = rng.integers(0, 9, R)
    rew = rng.standard_normal(R).astype(np.float32)
    done = np.zeros(R, np.float32)

    def update():
        with torch.no_grad():
            net.eval()
            net(torch.from_numpy(rng.standard_normal((1, 3)).astype(np.float32))).argmax(1)
            net.train()
        i = rng.integers(0, R, 64)
        s, s2 = torch.from_numpy(obs[i]), torch.from_numpy(nxt[i])
        a = torch.from_numpy(act[i]).unsqueeze(1)
        r, d = torch.from_numpy(rew[i]), torch.from_numpy(done[i])
        with torch.no_grad():
            y = r + 0.99 * (1 - d) * target(s2).max(1)[0]
        q = net(s).gather(1, a).squeeze(1)
        loss = torch.nn.functional.mse_loss(q, y)
        opt.zero_grad()
        loss.backward()
        opt.step()

    for _ in range(20):
        update()
    rates = []
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            update()
        rates.append(n / (time.perf_counter() - t0))
    return float(np.median(rates))


def main():
    print(f"torch {torch.__version__}; libblas.so.3 -> {os.path.realpath('/usr/lib/x86_64-linux-gnu/libblas.so.3')}")
    print(f"{'threads':>7} {'python upd/s':>13} {'C++ upd/s':>10} {'ratio':>7}")
    best_py = best_cpp = 0.0
    for threads in (1, 2):
        py = python_rate(threads, N)
        out = subprocess.run([BIN, str(N), str(threads)], check=True, capture_output=True, text=True)
        cpp = float(out.stdout.split()[0])
        best_py, best_cpp = max(best_py, py), max(best_cpp, cpp)
        print(f"{threads:>7} {py:13.1f} {cpp:10.1f} {cpp / py:6.2f}x")
    print(f"{'best':>7} {best_py:13.1f} {best_cpp:10.1f} {best_cpp / best_py:6.2f}x")
    print("(medians of 3 runs; ratio = C++ / Python; 'threads' is torch.set_num_threads for Python and")
    print(" dqn-train --threads for C++, which gives the threads to OpenBLAS; 'best' compares each at its best)")


if __name__ == "__main__":
    main()
