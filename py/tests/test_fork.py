"""Fork safety: rayon pools do not survive fork(); a forked child must rebuild them."""

from __future__ import annotations

import multiprocessing as mp
from typing import Any

import gymnasium
import numpy as np

import gvln
from gvln import _core

POINT_KW: dict[str, Any] = {"houses": 2, "episodes_per_house": 2, "depth_width_px": 64, "depth_height_px": 64}


def _step_inherited(venv: gvln.PointNavVectorEnv, q: Any) -> None:
    # runs in the forked child: the batch (and its thread pool) was built by the parent
    obs, *_ = venv.step(np.array([1, 2]))
    q.put((_core._fork_generation(), obs["goal"].copy()))


def test_inherited_batch_works_in_a_forked_child() -> None:
    venv = gvln.PointNavVectorEnv(num_envs=2, num_threads=2, copy=True, **POINT_KW)
    venv.reset(seed=4)
    venv.step(np.array([1, 1]))  # the pool has run in the parent
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    p = ctx.Process(target=_step_inherited, args=(venv, q))
    p.start()
    p.join(timeout=60)
    hung = p.is_alive()
    if hung:
        p.kill()
    assert not hung, "the child hung on the parent's dead thread pool"
    assert p.exitcode == 0
    generation, goal = q.get(timeout=5)
    assert generation == _core._fork_generation() + 1, "the child saw the fork"
    # the parent's own next step is what the child computed
    obs, *_ = venv.step(np.array([1, 2]))
    assert np.array_equal(obs["goal"], goal)


def test_async_vector_env_with_fork_context_equals_sync() -> None:
    fns = [lambda i=i: gymnasium.make("gvln/PointNav-v0", env_id=i, **POINT_KW) for i in range(2)]
    # build one env in the parent first, so the children inherit a module with live pools
    gymnasium.make("gvln/PointNav-v0", **POINT_KW).reset(seed=0)
    a = gymnasium.vector.AsyncVectorEnv(fns, context="fork")
    s = gymnasium.vector.SyncVectorEnv(fns)
    try:
        oa, _ = a.reset(seed=7)
        os_, _ = s.reset(seed=7)
        assert np.array_equal(oa["goal"], os_["goal"])
        for t in range(6):
            acts = np.array([1 + t % 3, 1 + (t + 1) % 3])
            oa, ra, ta, _, _ = a.step(acts)
            os_, rs, ts, _, _ = s.step(acts)
            assert np.array_equal(oa["goal"], os_["goal"]) and np.array_equal(ra, rs) and np.array_equal(ta, ts)
    finally:
        a.close()
        s.close()


def test_async_vector_env_fork_over_grounded() -> None:
    kw = {"houses": 2, "episodes_per_house": 2, "vocab_houses": 2}
    fns = [lambda i=i: gymnasium.make("gvln/Grounded-v0", env_id=i, **kw) for i in range(2)]
    a = gymnasium.vector.AsyncVectorEnv(fns, context="fork")
    try:
        a.reset(seed=3)
        _, r, _, _, infos = a.step(("garbage", "more garbage"))
        assert r.tolist() == [-1.0, -1.0]
    finally:
        a.close()
