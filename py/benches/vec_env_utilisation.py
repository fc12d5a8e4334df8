"""Where the native vector env's CPU goes: steps/s, CPU / wall (all threads) and CPU per env step
of ``gvln/Nav-v0`` for one configuration, over random FORWARD/LEFT/RIGHT steps.

    .venv-ci/bin/python py/benches/vec_env_utilisation.py NUM_ENVS STEPS NUM_THREADS

Run it for (1, 1), (8, 1) and (8, 2) in turn: CPU per step at 8 envs on one thread against one env
is the cost of eight envs' state in cache; CPU / wall below the thread count is idle workers.
"""

from __future__ import annotations

import sys
import time

import gymnasium
import numpy as np

import gvln  # noqa: F401  (registers the envs)


def main() -> None:
    n, steps, threads = (int(x) for x in sys.argv[1:4])
    env = gymnasium.make_vec("gvln/Nav-v0", num_envs=n, houses=4, num_threads=threads)
    env.reset(seed=0)
    acts = np.random.default_rng(0).integers(1, 4, size=(steps + 50, n))
    for t in range(50):
        env.step(acts[t])
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(steps):
        env.step(acts[50 + k])
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(
        f"num_envs={n} threads={threads}: {n * steps / wall:.0f} steps/s, CPU / wall {cpu / wall:.3f}, "
        f"CPU per env step {1e3 * cpu / (n * steps):.3f} ms"
    )


if __name__ == "__main__":
    main()
