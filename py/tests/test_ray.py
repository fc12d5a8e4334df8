"""gvln.ray on a local 2-CPU Ray cluster: sharded evaluation merges to the single-machine summary
bit for bit, a killed actor is replaced and its shards re-run with nothing lost or doubled, and
the rollout pool batches native vector envs (checked against the same envs stepped in-process)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

ray = pytest.importorskip("ray")

import gymnasium  # noqa: E402

import gvln  # noqa: E402
import gvln.ray as gray  # noqa: E402

from conftest import POINT_KW  # noqa: E402

EVAL: dict[str, Any] = {"split": "val_unseen", "episodes": 6, "seed": 5}


@pytest.fixture(scope="module", autouse=True)
def cluster() -> Iterator[None]:
    # workers import this module (its policies and exception class) by name, as users' modules are
    tests = str(Path(__file__).resolve().parent)
    ray.init(
        address="local",  # a fresh local cluster even where another one is running
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        runtime_env={"env_vars": {"PYTHONPATH": os.pathsep.join(filter(None, [tests, os.environ.get("PYTHONPATH")]))}},
    )
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def local() -> tuple[dict[str, Any], list[dict[str, Any]]]:
    summary, records = gvln.evaluate("pixel-oracle", return_episodes=True, **EVAL)
    return summary, records


def same(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert set(a) == set(b)
    for k in set(a) - {"seconds"}:
        assert a[k] == b[k], k


def test_sharded_evaluation_equals_the_single_machine_one(local: Any) -> None:
    summary, records = local
    streamed: list[dict[str, Any]] = []
    s, recs = gray.evaluate(
        "pixel-oracle", num_actors=2, chunk_size=1, on_episode=streamed.append, return_episodes=True, **EVAL
    )
    same(s, summary)
    assert recs == records
    assert sorted(r["episode_id"] for r in streamed) == sorted(r["episode_id"] for r in records)


class Boom(RuntimeError):
    pass


def explode(d: dict[str, Any]) -> str:
    raise Boom("model server on fire")


def test_policy_exceptions_cross_the_actor_boundary() -> None:
    with pytest.raises(Boom, match="on fire"):
        gray.evaluate(explode, num_actors=1, policy_kind="decision", with_messages=False, episodes=2)


def test_a_killed_actor_is_replaced_and_its_shards_rerun(local: Any) -> None:
    summary, records = local
    with gray.EvalPool("pixel-oracle", num_actors=2) as pool:
        victim = pool.actors[0]
        pid = ray.get(victim.pid.remote())
        seen: list[str] = []

        def kill_once(record: dict[str, Any]) -> None:
            seen.append(record["episode_id"])
            if len(seen) == 1:
                ray.kill(victim, no_restart=True)

        s, recs = pool.evaluate(**EVAL, chunk_size=1, on_episode=kill_once, return_episodes=True)
        assert pool.restarts == 1 and pool.actors[0] is not victim
        assert ray.get(pool.actors[0].pid.remote()) != pid
    # every episode exactly once, and the same numbers as one uninterrupted machine
    assert sorted(seen) == sorted(r["episode_id"] for r in records)
    assert recs == records
    same(s, summary)


def test_shards_of_a_subset_and_pool_reuse(local: Any) -> None:
    summary, records = local
    ids = [r["episode_id"] for r in records][1:4]
    single = gvln.evaluate("pixel-oracle", episode_ids=ids, **EVAL)
    with gray.EvalPool("pixel-oracle", num_actors=2) as pool:
        same(pool.evaluate(**EVAL, episode_ids=ids), single)
        same(pool.evaluate(**EVAL, episode_ids=ids, chunk_size=2), single)  # the same actors again
    with pytest.raises(gvln.ConfigError, match="unknown evaluation arguments"):
        gray.EvalPool("pixel-oracle", spleet="val")


def forward(obs: dict[str, np.ndarray]) -> np.ndarray:
    return np.ones(len(obs["goal"]), dtype=np.int64)


def test_rollout_pool_steps_like_in_process_envs() -> None:
    kw = {**POINT_KW, "max_episode_steps": 5}
    with gray.RolloutPool("gvln/PointNav-v0", num_actors=2, envs_per_actor=2, seed=7, **kw) as pool:
        obs, infos = pool.reset()
        assert obs["depth"].shape == (4, 64 * 64) and obs["goal"].shape == (4, 2)
        # the independent truth: each actor's envs built in this process with the same seeds
        refs: list[Any] = [
            gymnasium.make_vec("gvln/PointNav-v0", num_envs=2, copy=True, num_threads=1, **kw) for _ in range(2)
        ]
        ref_obs = [e.reset(seed=[7 + 2 * k, 8 + 2 * k])[0] for k, e in enumerate(refs)]
        assert np.array_equal(obs["goal"], np.concatenate([o["goal"] for o in ref_obs]))
        rng = np.random.default_rng(0)
        for _ in range(8):
            a = rng.integers(0, 4, size=4)
            o, r, te, tr, inf = pool.step(a)
            outs = [e.step(a[2 * k : 2 * k + 2]) for k, e in enumerate(refs)]
            assert np.array_equal(o["depth"], np.concatenate([x[0]["depth"] for x in outs]))
            assert np.array_equal(r, np.concatenate([x[1] for x in outs]))
            assert np.array_equal(te | tr, np.concatenate([x[2] | x[3] for x in outs]))
            assert not inf["restarted"].any()
        with pytest.raises(gvln.ShapeError, match="num_envs = 4"):
            pool.step(np.zeros(3, dtype=np.int64))


def check_episodes(batch: dict[str, Any], num_envs: int, steps: int) -> None:
    """Every done flag (outside reset-only steps) is one episode record and back, with the length
    and return of its transitions in the batch."""
    done = (batch["terminations"] | batch["truncations"]) & ~batch["autoreset"]
    flagged = sorted((int(t), int(i)) for t, i in zip(*np.nonzero(done), strict=True))
    assert sorted((ep["step"], ep["env"]) for ep in batch["episodes"]) == flagged
    assert batch["actions"].shape == (steps, num_envs) and batch["rewards"].shape == (steps, num_envs)
    for ep in batch["episodes"]:
        env, end = ep["env"], ep["step"]
        resets = [t for t in range(end + 1) if batch["autoreset"][t, env]]
        if resets:  # the episode began inside the batch, after the reset-only step
            start = resets[-1] + 1
            assert ep["length"] == end - start + 1
            assert ep["return"] == pytest.approx(batch["rewards"][start : end + 1, env].sum())
        else:
            assert ep["length"] >= end + 1


class DieOnce:
    """A policy that kills its actor process the first time any actor acts with it: the one that
    creates the marker file (atomically) dies, every other call acts forward."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        try:
            fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return forward(obs)
        os.close(fd)
        os._exit(1)


def test_rollout_sample_batches_episodes() -> None:
    kw = {**POINT_KW, "max_episode_steps": 4}
    with gray.RolloutPool("gvln/PointNav-v0", num_actors=2, envs_per_actor=2, seed=1, **kw) as pool:
        pool.reset()
        batch = pool.sample(forward, steps=11)
        assert batch["obs"]["depth"].shape == (11, 4, 64 * 64)
        check_episodes(batch, 4, 11)
        assert len(batch["episodes"]) >= 8  # 4-step episodes: two per env in 11 steps
        again = pool.sample(forward, steps=5)  # continues where the last sample stopped
        assert np.array_equal(again["obs"]["goal"][0], batch["last_obs"]["goal"])


def test_an_actor_dying_mid_sample_is_replaced_and_its_segment_rerun(tmp_path: Path) -> None:
    kw = {**POINT_KW, "max_episode_steps": 4}
    marker = str(tmp_path / "died")
    with gray.RolloutPool("gvln/PointNav-v0", num_actors=2, envs_per_actor=2, seed=1, **kw) as pool:
        pool.reset()
        batch = pool.sample(DieOnce(marker), steps=9)
        assert pool.restarts == 1 and Path(marker).exists()
        restarts = list(pool._slot_restarts)
    assert sorted(restarts) == [0, 1]
    check_episodes(batch, 4, 9)
    # each actor's segment equals a fresh one-actor pool from that actor's seeds: the survivor's
    # (1 + 2k + i) and the replacement's fresh ones (1 + 2k + i + num_envs)
    for k in range(2):
        with gray.RolloutPool("gvln/PointNav-v0", 1, 2, 1 + 2 * k + 4 * restarts[k], **kw) as fresh:
            fresh.reset()
            ref = fresh.sample(forward, steps=9)
        cols = slice(2 * k, 2 * k + 2)
        for key in ("actions", "rewards", "terminations", "truncations", "autoreset"):
            assert np.array_equal(batch[key][:, cols], ref[key]), (k, key)
        assert np.array_equal(batch["obs"]["goal"][:, cols], ref["obs"]["goal"])
        mine = [{**ep, "env": ep["env"] - 2 * k} for ep in batch["episodes"] if ep["env"] // 2 == k]
        assert mine == ref["episodes"]
