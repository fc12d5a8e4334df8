"""Steps/s of the native vector env next to gymnasium's AsyncVectorEnv and SyncVectorEnv over the
single env, measured in the same run (ratios are what matter; absolute numbers depend on the host).

    .venv-ci/bin/python py/benches/bench_vec_env.py [--steps 200] [--envs 1,2,4,8]

Each measurement reports the best of `--repeats` timed windows (default 3). Actions are uniform over
FORWARD/LEFT/RIGHT (no STOP), so episodes run to the step limit and
resets (which may build a house) stay rare; every env uses the same 4 houses (the default per-env cache size).
`--houses all --max-episode-steps 20` makes resets frequent over the whole split, where the native env's
one house cache shared by all envs beats the peers' private per-env caches.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np

import gvln

KW: dict[str, Any] = {"houses": 4}  # <= house_cache_size (4): after warm-up no house is rebuilt


#: Timed windows per measurement; the best is reported (other jobs on a shared host only ever slow
#: a window down, so the fastest window is the least disturbed estimate). Set by --repeats.
REPEATS = [3]


def rate(step: Callable[[np.ndarray], Any], n: int, steps: int, rng: np.random.Generator) -> float:
    warm = max(5, steps // 10)
    acts = rng.integers(1, 4, size=(warm + REPEATS[0] * steps, n))
    for t in range(warm):
        step(acts[t])
    best = 0.0
    for r in range(REPEATS[0]):
        t0 = time.perf_counter()
        for t in range(warm + r * steps, warm + (r + 1) * steps):
            step(acts[t])
        best = max(best, n * steps / (time.perf_counter() - t0))
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--envs", default="1,2,4,8")
    ap.add_argument("--no-peers", action="store_true", help="skip AsyncVectorEnv/SyncVectorEnv")
    ap.add_argument("--houses", default="4", help="houses of the split to use, or 'all' (whole split)")
    ap.add_argument("--max-episode-steps", type=int, default=None, help="small values make resets frequent")
    ap.add_argument("--no-pointnav", action="store_true", help="skip the PointNav-v0 rows")
    ap.add_argument("--repeats", type=int, default=3, help="timed windows per measurement (best reported)")
    args = ap.parse_args()
    REPEATS[0] = max(1, args.repeats)
    KW.clear()
    if args.houses != "all":
        KW["houses"] = int(args.houses)
    if args.max_episode_steps is not None:
        KW["max_episode_steps"] = args.max_episode_steps
    rng = np.random.default_rng(0)
    print("load average at start: {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    print(f"gvln/Nav-v0, groundingvln rig (960x256 stitched RGB-D), env steps/s, config {KW}")
    print(f"{'envs':>4} {'native':>9} {'async':>9} {'sync':>9} {'native/async':>12} {'native/sync':>11}")
    for n in (int(x) for x in args.envs.split(",")):
        native = gymnasium.make_vec("gvln/Nav-v0", num_envs=n, **KW)
        native.reset(seed=0)
        r_native = rate(lambda a, e=native: e.step(a), n, args.steps, rng)
        native.close()
        r_async = r_sync = float("nan")
        if not args.no_peers:
            fns = [lambda i=i: gvln.NavEnv(env_id=i, copy=False, **KW) for i in range(n)]
            a_env = gymnasium.vector.AsyncVectorEnv(fns)
            a_env.reset(seed=0)
            r_async = rate(lambda a, e=a_env: e.step(a), n, max(20, args.steps // 2), rng)
            a_env.close()
            s_env = gymnasium.vector.SyncVectorEnv(fns)
            s_env.reset(seed=0)
            r_sync = rate(lambda a, e=s_env: e.step(a), n, max(20, args.steps // 2), rng)
            s_env.close()
        print(
            f"{n:>4} {r_native:>9.0f} {r_async:>9.0f} {r_sync:>9.0f}",
            f"{r_native / r_async:>12.2f} {r_native / r_sync:>11.2f}",
        )
    if args.no_pointnav:
        return
    print("gvln/PointNav-v0, 128x128 depth, native vector env steps/s (raw: _core.VecEnv.step alone, no Python layer)")
    print(f"{'envs':>4} {'native':>9} {'raw':>9} {'python %':>9}")
    for n in (int(x) for x in args.envs.split(",")):
        env = gymnasium.make_vec("gvln/PointNav-v0", num_envs=n, **KW)
        env.reset(seed=0)
        core = env.unwrapped._core  # type: ignore[attr-defined]
        r_env = rate(lambda a, e=env: e.step(a), n, args.steps * 5, rng)
        r_raw = rate(lambda a, c=core: c.step(a), n, args.steps * 5, rng)
        print(f"{n:>4} {r_env:>9.0f} {r_raw:>9.0f} {100 * (r_raw / r_env - 1):>9.1f}")
        env.close()
    print("load average at end: {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))


if __name__ == "__main__":
    main()
