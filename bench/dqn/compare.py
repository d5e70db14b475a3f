#!/usr/bin/python3
"""bench/dqn: the full DQN update of dqn-train (C++) against the same loop in PyTorch from Python
(Debian python3-torch, the same libtorch), side by side.

One update = one action-selection forward of a single state, sample a batch of 64 from the replay
buffer, the target forward on the next states, MSE loss, backward, Adam step; network
3-512-512-512-9 with dropout 0.1 (the thesis preset).

Rows, all in this one command, each a median of 3 runs of UPDATES updates:
  python, threads 1 / 2     torch.set_num_threads(1 / 2); OpenBLAS keeps its own thread count
  C++ onednn, 2 lanes       dqn-train's default: oneDNN GEMMs, two lanes
  C++ onednn, 1 lane
  C++ aten, 2 lanes         the same learner with its GEMMs through ATen (OpenBLAS)
The Python rows and the aten row depend on which kernels OpenBLAS runs, which OPENBLAS_CORETYPE
picks when the library loads: the table is printed for the environment's setting and, when the CPU
has AVX-512, again with OPENBLAS_CORETYPE=SkylakeX, so Python gets its best BLAS too.

usage: bench/dqn/compare.py [BENCH_DQN_BINARY] [UPDATES]
"""
import os
import subprocess
import sys
import time

BIN = sys.argv[1] if len(sys.argv) > 1 else "build/bench/bench-dqn"
N = int(sys.argv[2]) if len(sys.argv) > 2 else 200


def python_rate(threads, n):
    import numpy as np
    import torch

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


def run_python(threads, env):
    out = subprocess.run([sys.executable, __file__, "--python", str(threads), str(N)], check=True,
                         capture_output=True, text=True, env=env)
    return float(out.stdout.split()[0])


def run_cpp(threads, gemm, env):
    out = subprocess.run([BIN, str(N), str(threads), gemm], check=True, capture_output=True, text=True, env=env)
    rate, core = out.stdout.split()[:2]
    return float(rate), core


def has_avx512():
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((l for l in f if l.startswith("flags")), "")
        return all(x in flags.split() for x in ("avx512f", "avx512bw", "avx512dq", "avx512vl"))
    except OSError:
        return False


def table(label, env):
    print(f"\nOpenBLAS kernels: {label}")
    py = {t: run_python(t, env) for t in (1, 2)}
    cpp2, core = run_cpp(2, "onednn", env)
    cpp1, _ = run_cpp(1, "onednn", env)
    aten2, _ = run_cpp(2, "aten", env)
    best_py = max(py.values())
    print(f"  (OpenBLAS reports: {core})")
    print(f"  {'loop':<24} {'updates/s':>10} {'vs best python':>15}")
    for name, rate in ((f"python, threads 1", py[1]), (f"python, threads 2", py[2]),
                       ("C++ onednn, 2 lanes", cpp2), ("C++ onednn, 1 lane", cpp1), ("C++ aten, 2 lanes", aten2)):
        print(f"  {name:<24} {rate:10.1f} {rate / best_py:14.2f}x")
    return cpp2 / best_py


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--python":
        print(python_rate(int(sys.argv[2]), int(sys.argv[3])))
        return
    import torch
    print(f"torch {torch.__version__}; libblas.so.3 -> {os.path.realpath('/usr/lib/x86_64-linux-gnu/libblas.so.3')}")
    env = dict(os.environ)
    setting = env.get("OPENBLAS_CORETYPE")
    ratios = [("environment's", table(f"the environment's (OPENBLAS_CORETYPE={setting or 'unset, autodetected'})", env))]
    if has_avx512() and setting != "SkylakeX":
        ratios.append(("SkylakeX", table("OPENBLAS_CORETYPE=SkylakeX", dict(env, OPENBLAS_CORETYPE="SkylakeX"))))
    print()
    for name, r in ratios:
        print(f"ratio, dqn-train's default (onednn, 2 lanes) / best python, {name} OpenBLAS kernels: {r:.2f}x")
    print("(medians of 3 runs of", N, "updates; the machine is shared, so rows move between runs: compare within a table)")


if __name__ == "__main__":
    main()
