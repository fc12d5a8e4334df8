"""Steps/s of contenders that take turns: persistent worker processes run short windows of
``gvln/Nav-v0`` steps one after another (order reversed every window), so the slow phases of a
noisy shared host hit every contender alike. Read the per-window ratios (median and IQR over
the windows of the first contender's rate divided by each one's), not the absolute rates.

    .venv-ci/bin/python py/benches/bench_interleaved.py [--envs 8] [--windows 30] [--steps 100]
        [CONTENDER ...]

A contender is ``name=kind`` or ``name=kind@PYTHONPATH``: kind ``native`` (``gymnasium.make_vec``,
the Rust vector env), ``async`` (``gymnasium.vector.AsyncVectorEnv`` over the single env) or
``sync`` (``SyncVectorEnv``); a PYTHONPATH puts another build of ``gvln`` first (A/B of two wheels:
``old=native@/tmp/old new=native``). Default: ``native async sync``. Actions are uniform over
FORWARD/LEFT/RIGHT; every env uses the same 4 houses, as in ``bench_vec_env.py``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

import numpy as np

WORKER = r"""
import sys, time
import gymnasium, numpy as np
import gvln  # noqa: F401
kind, n, steps = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
single = lambda: gymnasium.make("gvln/Nav-v0", houses=4)
if kind == "native":
    env = gymnasium.make_vec("gvln/Nav-v0", num_envs=n, houses=4)
elif kind == "async":
    env = gymnasium.vector.AsyncVectorEnv([single] * n)
else:
    env = gymnasium.vector.SyncVectorEnv([single] * n)
env.reset(seed=0)
rng = np.random.default_rng(0)
for _ in range(30):
    env.step(rng.integers(1, 4, size=n))
print("ready", flush=True)
for _ in sys.stdin:
    acts = rng.integers(1, 4, size=(steps, n))
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(acts[k])
    print(n * steps / (time.perf_counter() - t0), flush=True)
env.close()
"""


def run(contenders: list[tuple[str, str, str | None]], n: int, windows: int, steps: int) -> list[list[float]]:
    procs = []
    for _, kind, path in contenders:
        env = dict(os.environ)
        if path:
            env["PYTHONPATH"] = os.pathsep.join(x for x in (path, env.get("PYTHONPATH")) if x)
        p = subprocess.Popen(
            [sys.executable, "-c", WORKER, kind, str(n), str(steps)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        assert p.stdin is not None and p.stdout is not None
        if p.stdout.readline().strip() != "ready":
            raise RuntimeError(f"worker {kind} failed to start")
        procs.append(p)
    rates: list[list[float]] = [[] for _ in procs]
    try:
        for w in range(windows):
            order = range(len(procs)) if w % 2 == 0 else reversed(range(len(procs)))
            for i in order:
                p = procs[i]
                assert p.stdin is not None and p.stdout is not None
                p.stdin.write("go\n")
                p.stdin.flush()
                line = p.stdout.readline()
                if not line.strip():
                    raise RuntimeError(f"worker {contenders[i][0]} ({contenders[i][1]}) died (exit {p.wait()})")
                rates[i].append(float(line))
    except BaseException:
        for p in procs:
            p.kill()
        raise
    finally:
        for p in procs:
            if p.stdin is not None and not p.stdin.closed:
                p.stdin.close()
            p.wait()
    return rates


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--envs", default="8", help="comma-separated num_envs values")
    ap.add_argument("--windows", type=int, default=30)
    ap.add_argument("--steps", type=int, default=100, help="vector steps per window")
    ap.add_argument("contenders", nargs="*", default=["native=native", "async=async", "sync=sync"])
    a = ap.parse_args()
    contenders = []
    for c in a.contenders:
        name, _, rest = c.partition("=")
        kind, _, path = (rest or name).partition("@")
        if kind not in ("native", "async", "sync"):
            raise SystemExit(f"unknown kind {kind!r} in {c!r}: native, async or sync")
        contenders.append((name, kind, path or None))
    print(f"load average at start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for n in (int(x) for x in a.envs.split(",")):
        rates = run(contenders, n, a.windows, a.steps)
        first = np.array(rates[0])
        print(f"num_envs={n}, {a.windows} windows of {a.steps} steps each:")
        for (name, kind, _), r in zip(contenders, rates, strict=True):
            q = first / np.array(r)
            print(
                f"  {name:>8} ({kind:6}) median {np.median(r):7.0f} steps/s; {contenders[0][0]} / {name} per window: "
                f"median {np.median(q):.3f} (IQR {np.percentile(q, 25):.3f}-{np.percentile(q, 75):.3f})"
            )
    print(f"load average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
