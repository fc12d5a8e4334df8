"""Evaluation throughput (episodes/s) of gvln.ray with 1 and 2 actors next to the in-process
evaluator with 1 and 2 threads, measured in the same run on a local Ray cluster (ratios are what
matter; absolute numbers depend on the host).

    python py/benches/bench_ray.py [--episodes 16] [--policies pixel-oracle,shortest-path]

Every measured run is warm: the in-process evaluator and every actor have generated the episode
set once before (``gvln`` caches it per process), so the Ray figure is the cost of shipping
shards and records, not of Ray's start-up or the actors' first generation (both printed apart).
Each Ray actor runs one evaluator thread (``num_cpus=1``), so 2 actors use the same two cores as
2 in-process threads. The merged summary is checked to equal the in-process one.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import ray

import gvln
import gvln.ray as gray


def timed(f: Any) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = f()
    return time.perf_counter() - t0, out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=16)
    ap.add_argument("--policies", default="pixel-oracle,shortest-path")
    ap.add_argument("--chunk-size", type=int, default=None, help="episodes per shard (default: ~4 shards per actor)")
    args = ap.parse_args()
    n = args.episodes
    kw: dict[str, Any] = {"split": "val_unseen", "episodes": n, "seed": 0}

    t_init, _ = timed(lambda: ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False))
    print(f"ray.init (local, 2 CPUs): {t_init:.2f} s")
    rows = []
    for policy in args.policies.split(","):
        gvln.evaluate(policy, **kw)  # warm: the set generated and cached in this process
        local: dict[int, tuple[float, dict[str, Any]]] = {}
        for threads in (1, 2):
            local[threads] = timed(lambda t=threads, p=policy: gvln.evaluate(p, num_threads=t, **kw))
        for actors in (1, 2):
            t_pool, pool = timed(lambda a=actors, p=policy: gray.EvalPool(p, num_actors=a))
            t_cold, _ = timed(lambda p=pool: p.evaluate(**kw, chunk_size=args.chunk_size))
            t_warm, s = timed(lambda p=pool: p.evaluate(**kw, chunk_size=args.chunk_size))
            pool.shutdown()
            ref = local[actors][1]
            same = all(s[k] == ref[k] for k in ref if k not in ("seconds",))
            base = local[actors][0]
            rows.append((policy, actors, n / t_warm, n / base, base / t_warm, t_pool, t_cold, same))
        for threads in (1, 2):
            print(f"{policy}: in-process {threads} thread(s): {n / local[threads][0]:.2f} episodes/s")
    print()
    print(
        "| policy | actors | Ray episodes/s | in-process episodes/s (same threads) | Ray / in-process "
        "| pool start (s) | first run (s) | summary identical |"
    )
    print("| :-- | --: | --: | --: | --: | --: | --: | :-: |")
    for policy, actors, r, loc, ratio, t_pool, t_cold, same in rows:
        print(f"| {policy} | {actors} | {r:.2f} | {loc:.2f} | {ratio:.2f} | {t_pool:.2f} | {t_cold:.2f} | {same} |")
    ray.shutdown()


if __name__ == "__main__":
    main()
