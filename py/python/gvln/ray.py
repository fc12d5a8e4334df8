"""Ray-distributed evaluation and rollouts (``pip install gvln[ray]``).

- :func:`evaluate` / :class:`EvalPool`: a pool of Ray actors, each an evaluator process, evaluates
  the generated episodes of a split in shards by episode id, streams the per-episode records as
  shards finish, and merges them (in episode-set order, through the Rust summary) into the summary
  ``gvln.evaluate`` gives on one machine for the same episodes and seed: the same numbers, bit for
  bit (only ``seconds`` differs). An actor that dies is replaced and its unfinished shards re-run;
  a shard's records are taken only once, whole, so no episode is lost or counted twice.
- :class:`RolloutPool`: actors each holding a native vector env (``gymnasium.make_vec``), stepped
  together as one batch (``reset``/``step``) or sampled for ``steps`` steps actor-side with a
  picklable policy (``sample``), returning batched numpy arrays.

Policies cross process boundaries by pickling: a built-in name, an ``{"http": {"base_url": ...,
"model": ...}}`` spec (every actor builds its own HTTP client to the one served model) or a
picklable callable (module-level function, ``functools.partial``, cloudpickle-able closure).

Works with a local ``ray.init()`` and with a cluster (``ray.init(address="ray://host:10001")`` or
``"auto"``); ``ray.init()`` is called with defaults when Ray is not initialized yet.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

try:
    import ray
    from ray.exceptions import ActorUnavailableError, RayActorError
except ImportError as e:  # pragma: no cover - exercised only without ray
    raise ImportError("gvln.ray needs Ray: install it with `pip install gvln[ray]` (or `pip install ray`)") from e

import gvln
from gvln import _core

__all__ = ["EvalPool", "RolloutPool", "evaluate"]

#: Errors meaning "the actor process is gone (or unreachable)": its work is re-run elsewhere.
_ACTOR_LOST = (RayActorError, ActorUnavailableError)

#: Keyword arguments an evaluation shard passes through to ``gvln.evaluate``.
_EVAL_KEYS = frozenset({"task", "style", "rig", "depth_noise", "pose", "policy_kind", "with_messages"})


def _kill(actor: Any) -> None:
    try:
        ray.kill(actor, no_restart=True)
    except Exception:  # noqa: BLE001 - already gone is fine
        pass


def _ensure_ray() -> None:
    if not ray.is_initialized():
        ray.init()


class _EvalWorker:
    """One evaluator process; runs shards of episode ids."""

    def __init__(self, policy: Any, eval_kwargs: dict[str, Any], num_threads: int) -> None:
        self.policy = policy
        self.eval_kwargs = eval_kwargs
        self.num_threads = num_threads

    def run(self, split: str, episodes: int, seed: int, ids: list[str]) -> tuple[str, list[dict[str, Any]]]:
        summary, records = gvln.evaluate(
            self.policy,
            split=split,
            episodes=episodes,
            seed=seed,
            episode_ids=ids,
            return_episodes=True,
            num_threads=self.num_threads,
            **self.eval_kwargs,
        )
        return str(summary["policy"]), records

    def pid(self) -> int:
        import os

        return os.getpid()


class EvalPool:
    """``num_actors`` Ray actors evaluating ``policy`` (see the module docs for what a policy may be).

    ``num_threads`` are the evaluator threads per actor (``num_cpus`` reserved per actor likewise);
    ``max_restarts`` bounds how many dead actors are replaced over the pool's life before the run
    fails; ``actor_options`` go to ``ray.remote(...).options`` (e.g. ``{"resources": ...}``).
    Keyword arguments (``task``, ``style``, ``rig``, ``depth_noise``, ``pose``, ``policy_kind``,
    ``with_messages``) are those of ``gvln.evaluate``.
    """

    def __init__(
        self,
        policy: Any,
        *,
        num_actors: int = 2,
        num_threads: int = 1,
        max_restarts: int = 3,
        actor_options: dict[str, Any] | None = None,
        **eval_kwargs: Any,
    ) -> None:
        if num_actors < 1:
            raise _core.ConfigError(f"num_actors = {num_actors} must be >= 1")
        if num_threads < 1:
            raise _core.ConfigError(f"num_threads = {num_threads} must be >= 1 (threads per actor)")
        unknown = set(eval_kwargs) - _EVAL_KEYS
        if unknown:
            raise _core.ConfigError(
                f"unknown evaluation arguments {sorted(unknown)}; expected among {sorted(_EVAL_KEYS)}"
            )
        _ensure_ray()
        options = {"num_cpus": num_threads, **(actor_options or {})}
        self._cls = ray.remote(_EvalWorker).options(**options)
        self._args = (policy, dict(eval_kwargs), num_threads)
        self.max_restarts = max_restarts
        #: Dead actors replaced so far.
        self.restarts = 0
        #: The live actor handles, one per slot (a replaced actor gets a new handle in its slot).
        self.actors: list[Any] = [self._cls.remote(*self._args) for _ in range(num_actors)]
        self._generation = [0] * num_actors

    def _replace(self, slot: int, cause: BaseException) -> None:
        if getattr(cause, "actor_init_failed", False):
            raise cause  # the actor cannot even be built here (bad policy pickle, import error): no retry
        if self.restarts >= self.max_restarts:
            raise RuntimeError(
                f"evaluation actor {slot} died and max_restarts = {self.max_restarts} is used up: {cause}"
            ) from cause
        self.restarts += 1
        _kill(self.actors[slot])
        self.actors[slot] = self._cls.remote(*self._args)
        self._generation[slot] += 1

    def stream(
        self,
        split: str = "val_unseen",
        episodes: int = 100,
        *,
        seed: int = 0,
        episode_ids: Sequence[str] | None = None,
        chunk_size: int | None = None,
        in_flight: int = 2,
    ) -> Iterator[dict[str, Any]]:
        """Yield each episode record as its shard finishes (completion order). Shards are
        consecutive runs of ``chunk_size`` ids of the set (default: about four shards per actor);
        each actor keeps ``in_flight`` shards queued so it never waits for the driver. The
        policy's name is in :attr:`policy_name` once the first shard is back."""
        ids = (
            list(episode_ids)
            if episode_ids is not None
            else _core.episode_ids(split=split, episodes=episodes, seed=seed, **self._set_kwargs())
        )
        if len(set(ids)) != len(ids):
            raise _core.ConfigError("episode_ids holds an id twice")
        n_actors = len(self.actors)
        if (chunk_size is not None and chunk_size < 1) or in_flight < 1:
            raise _core.ConfigError(f"chunk_size = {chunk_size} and in_flight = {in_flight} must be >= 1")
        size = chunk_size or max(1, -(-len(ids) // (4 * n_actors)))
        pending: deque[list[str]] = deque(ids[i : i + size] for i in range(0, len(ids), size))
        running: dict[Any, tuple[int, int, list[str]]] = {}
        seen: set[str] = set()

        def fill(slot: int) -> None:
            while pending and sum(1 for s, _, _ in running.values() if s == slot) < in_flight:
                chunk = pending.popleft()
                ref = self.actors[slot].run.remote(split, episodes, seed, chunk)
                running[ref] = (slot, self._generation[slot], chunk)

        for slot in range(n_actors):
            fill(slot)
        while running:
            (ref,), _ = ray.wait(list(running), num_returns=1)
            slot, generation, chunk = running.pop(ref)
            try:
                name, records = ray.get(ref)
            except _ACTOR_LOST as e:
                if generation == self._generation[slot]:
                    self._replace(slot, e)
                pending.appendleft(chunk)
                fill(slot)
                continue
            self.policy_name = name
            got = [r["episode_id"] for r in records]
            if sorted(got) != sorted(chunk) or seen.intersection(got):
                raise RuntimeError(f"shard {chunk} came back with episodes {got} (a gvln bug)")
            seen.update(got)
            fill(slot)
            yield from records

    def evaluate(
        self,
        split: str = "val_unseen",
        episodes: int = 100,
        *,
        seed: int = 0,
        episode_ids: Sequence[str] | None = None,
        on_episode: Callable[[dict[str, Any]], Any] | None = None,
        chunk_size: int | None = None,
        return_episodes: bool = False,
    ) -> Any:
        """Evaluate every shard, call ``on_episode`` with each record as it arrives, and return the
        merged summary dict (``(summary, records)`` in set order with ``return_episodes``)."""
        t0 = time.perf_counter()
        order = (
            list(episode_ids)
            if episode_ids is not None
            else _core.episode_ids(split=split, episodes=episodes, seed=seed, **self._set_kwargs())
        )
        by_id: dict[str, dict[str, Any]] = {}
        for record in self.stream(split, episodes, seed=seed, episode_ids=order, chunk_size=chunk_size):
            by_id[record["episode_id"]] = record
            if on_episode is not None:
                on_episode(record)
        records = [by_id[i] for i in order]
        summary = _core.summarize(records, policy=self.policy_name, seconds=time.perf_counter() - t0)
        return (summary, records) if return_episodes else summary

    def _set_kwargs(self) -> dict[str, Any]:
        kw = self._args[1]
        return {k: kw[k] for k in ("task", "style") if k in kw}

    def shutdown(self) -> None:
        """Kill the actors."""
        for a in self.actors:
            _kill(a)
        self.actors = []

    def __enter__(self) -> EvalPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()

    policy_name: str = "python"


def evaluate(
    policy: Any,
    split: str = "val_unseen",
    episodes: int = 100,
    *,
    num_actors: int = 2,
    seed: int = 0,
    episode_ids: Sequence[str] | None = None,
    on_episode: Callable[[dict[str, Any]], Any] | None = None,
    num_threads: int = 1,
    chunk_size: int | None = None,
    return_episodes: bool = False,
    **eval_kwargs: Any,
) -> Any:
    """``gvln.evaluate`` on ``num_actors`` Ray actors (an :class:`EvalPool` for one run): the same
    summary for the same ``split``, ``episodes``, ``seed`` and arguments, with ``on_episode``
    streaming each record as it arrives."""
    with EvalPool(policy, num_actors=num_actors, num_threads=num_threads, **eval_kwargs) as pool:
        return pool.evaluate(
            split,
            episodes,
            seed=seed,
            episode_ids=episode_ids,
            on_episode=on_episode,
            chunk_size=chunk_size,
            return_episodes=return_episodes,
        )


# ---------------------------------------------------------------------------------------------------------------------
# Rollouts


def _merge_infos(parts: list[dict[str, Any]], sizes: list[int]) -> dict[str, Any]:
    """Concatenate gymnasium vector-env infos (arrays with ``_key`` masks) along the env axis; a key
    missing from a part is filled with zeros (``None`` for object arrays) and a False mask."""
    keys = sorted({k for p in parts for k in p if not k.startswith("_")})
    out: dict[str, Any] = {}
    for k in keys:
        vals, masks = [], []
        like = next(np.asarray(p[k]) for p in parts if k in p)
        for p, n in zip(parts, sizes, strict=True):
            if k in p:
                vals.append(np.asarray(p[k]))
                masks.append(np.asarray(p.get("_" + k, np.ones(n, dtype=bool))))
            else:
                fill = np.full((n, *like.shape[1:]), None if like.dtype == object else 0, dtype=like.dtype)
                vals.append(fill)
                masks.append(np.zeros(n, dtype=bool))
        out[k] = np.concatenate(vals)
        out["_" + k] = np.concatenate(masks)
    return out


class _RolloutWorker:
    """One process holding a native vector env of ``num_envs`` sub-envs."""

    def __init__(self, env_id: str, num_envs: int, env_kwargs: dict[str, Any], first_env: int) -> None:
        import gymnasium

        import gvln  # noqa: F401 (registers the envs in this process)

        # a gvln vector env: its reset takes one seed per sub-env
        self.env: Any = gymnasium.make_vec(env_id, num_envs=num_envs, copy=True, **env_kwargs)
        self.num_envs = num_envs
        self.first_env = first_env
        self.returns = np.zeros(num_envs)
        self.lengths = np.zeros(num_envs, dtype=np.int64)
        self.autoreset = np.zeros(num_envs, dtype=bool)

    def reset(self, seeds: list[int]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        self.returns[:] = 0.0
        self.lengths[:] = 0
        self.autoreset[:] = False
        obs, infos = self.env.reset(seed=seeds)
        self.obs = obs
        return obs, infos

    def _advance(self, actions: np.ndarray, t: int, episodes: list[dict[str, Any]]) -> tuple[Any, ...]:
        """Step, keep the running return and length of every episode, and append the episodes
        that ended. NEXT_STEP autoreset: the step after a done only resets that env; it is no
        transition of any episode."""
        obs, rew, term, trunc, infos = self.env.step(actions)
        live = ~self.autoreset
        self.returns[live] += rew[live]
        self.lengths[live] += 1
        for i in np.flatnonzero((term | trunc) & live):
            ep: dict[str, Any] = {
                "env": self.first_env + int(i),
                "step": t,
                "return": float(self.returns[i]),
                "length": int(self.lengths[i]),
                "terminated": bool(term[i]),
            }
            for k in ("success", "spl"):
                if k in infos and infos["_" + k][i]:
                    ep[k] = infos[k][i].item()
            episodes.append(ep)
            self.returns[i], self.lengths[i] = 0.0, 0
        self.autoreset = term | trunc
        self.obs = obs
        return obs, rew, term, trunc, infos

    def step(self, actions: np.ndarray) -> tuple[Any, ...]:
        return self._advance(actions, 0, [])

    def sample(self, policy: Callable[[dict[str, np.ndarray]], Any], steps: int) -> dict[str, Any]:
        cols: dict[str, list[Any]] = {k: [] for k in ("actions", "rewards", "terminations", "truncations", "autoreset")}
        obs_t: list[dict[str, np.ndarray]] = []
        episodes: list[dict[str, Any]] = []
        for t in range(steps):
            a = np.asarray(policy(self.obs))
            obs_t.append(self.obs)
            cols["autoreset"].append(self.autoreset.copy())
            _, rew, term, trunc, _ = self._advance(a, t, episodes)
            cols["actions"].append(a)
            cols["rewards"].append(np.asarray(rew, dtype=np.float64))
            cols["terminations"].append(np.asarray(term).copy())
            cols["truncations"].append(np.asarray(trunc).copy())
        out: dict[str, Any] = {k: np.stack(v) for k, v in cols.items()}
        out["obs"] = {k: np.stack([o[k] for o in obs_t]) for k in obs_t[0]}
        out["episodes"] = episodes
        out["last_obs"] = self.obs
        return out

    def pid(self) -> int:
        import os

        return os.getpid()


class RolloutPool:
    """``num_actors`` Ray actors, each a native ``gymnasium.make_vec(env_id, envs_per_actor)``,
    driven as one batch of ``num_envs = num_actors * envs_per_actor`` envs (actor ``k`` holds envs
    ``k * envs_per_actor ...``). Sub-env ``i`` is reset with seed ``seed + i`` (its episode
    sequence); an actor replaced after dying resets its envs with fresh seeds (``seed + i +
    num_envs * r`` for its ``r``-th replacement) so no episode is repeated.

    - ``reset()`` -> ``(obs, infos)`` and ``step(actions)`` -> ``(obs, rewards, terminations,
      truncations, infos)``: the vector-env API over all actors (NEXT_STEP autoreset). An actor lost
      during ``step`` is replaced and its envs reset: their unfinished episodes are dropped (never
      reported as finished) and ``infos["restarted"]`` marks them.
    - ``sample(policy, steps)``: every actor runs ``policy(obs) -> actions`` on its own batch for
      ``steps`` steps, continuing from the current state. Returns ``obs`` (a dict of
      ``[steps, num_envs, ...]`` arrays, the observation each action saw), ``actions``,
      ``rewards``, ``terminations``, ``truncations``, ``autoreset`` (``[steps, num_envs]``; True
      where the step only reset the env, NEXT_STEP semantics) and ``episodes`` (one dict per
      episode that ended inside the sample: ``env``, ``step``, ``return``, ``length``,
      ``terminated``, ``success``/``spl`` where the env reports them). An actor lost mid-sample is
      replaced and its whole segment re-run from fresh resets, so every episode appears exactly
      once, with a matching done flag in the arrays.
    """

    def __init__(
        self,
        env_id: str,
        num_actors: int = 2,
        envs_per_actor: int = 1,
        seed: int = 0,
        *,
        max_restarts: int = 3,
        actor_options: dict[str, Any] | None = None,
        **env_kwargs: Any,
    ) -> None:
        if num_actors < 1 or envs_per_actor < 1:
            raise _core.ConfigError(f"num_actors = {num_actors} and envs_per_actor = {envs_per_actor} must be >= 1")
        _ensure_ray()
        env_kwargs.setdefault("num_threads", 1)
        self._cls = ray.remote(_RolloutWorker).options(**{"num_cpus": 1, **(actor_options or {})})
        self.env_id, self.envs_per_actor, self.seed = env_id, envs_per_actor, seed
        self.num_envs = num_actors * envs_per_actor
        self._env_kwargs = env_kwargs
        self.max_restarts = max_restarts
        #: Dead actors replaced so far, and per slot.
        self.restarts = 0
        self._slot_restarts = [0] * num_actors
        self.actors: list[Any] = [self._spawn(k) for k in range(num_actors)]

    def _spawn(self, slot: int) -> Any:
        return self._cls.remote(self.env_id, self.envs_per_actor, self._env_kwargs, slot * self.envs_per_actor)

    def _seeds(self, slot: int) -> list[int]:
        first = slot * self.envs_per_actor
        r = self._slot_restarts[slot]
        return [self.seed + first + i + self.num_envs * r for i in range(self.envs_per_actor)]

    def _replace(self, slot: int, cause: BaseException) -> None:
        if getattr(cause, "actor_init_failed", False):
            raise cause  # the actor cannot even be built here (bad policy pickle, import error): no retry
        if self.restarts >= self.max_restarts:
            raise RuntimeError(
                f"rollout actor {slot} died and max_restarts = {self.max_restarts} is used up: {cause}"
            ) from cause
        self.restarts += 1
        self._slot_restarts[slot] += 1
        _kill(self.actors[slot])
        self.actors[slot] = self._spawn(slot)

    def _call_all(
        self, method: str, args_of: Callable[[int], tuple[Any, ...]], on_lost: Callable[[int], Any]
    ) -> list[Any]:
        refs = [getattr(a, method).remote(*args_of(k)) for k, a in enumerate(self.actors)]
        out = []
        for k, ref in enumerate(refs):
            try:
                out.append(ray.get(ref))
            except _ACTOR_LOST as e:
                self._replace(k, e)
                out.append(on_lost(k))
        return out

    def _reset_slot(self, k: int) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        # A fresh actor: reset it (and retry once more if it dies at once).
        for _ in range(self.max_restarts + 1):
            try:
                result: tuple[dict[str, np.ndarray], dict[str, Any]] = ray.get(
                    self.actors[k].reset.remote(self._seeds(k))
                )
                return result
            except _ACTOR_LOST as e:
                self._replace(k, e)
        raise RuntimeError(f"rollout actor {k} keeps dying on reset")

    def reset(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset every env (sub-env ``i`` with its current seed) and return the batched ``(obs, infos)``."""
        parts = self._call_all("reset", lambda k: (self._seeds(k),), self._reset_slot)
        return self._cat_obs([p[0] for p in parts]), _merge_infos([p[1] for p in parts], self._sizes())

    def step(self, actions: Any) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One step of every env; ``actions`` has ``num_envs`` entries."""
        a = np.asarray(actions)
        if a.shape[:1] != (self.num_envs,):
            raise _core.ShapeError(f"actions shape {a.shape} must start with num_envs = {self.num_envs}")
        n = self.envs_per_actor
        restarted = np.zeros(self.num_envs, dtype=bool)

        def lost(k: int) -> tuple[Any, ...]:
            obs, infos = self._reset_slot(k)
            restarted[k * n : (k + 1) * n] = True
            z = np.zeros(n, dtype=bool)
            return obs, np.zeros(n), z, z.copy(), infos

        parts = self._call_all("step", lambda k: (a[k * n : (k + 1) * n],), lost)
        infos = _merge_infos([p[4] for p in parts], self._sizes())
        infos["restarted"], infos["_restarted"] = restarted, restarted.copy()
        return (
            self._cat_obs([p[0] for p in parts]),
            np.concatenate([np.asarray(p[1], dtype=np.float64) for p in parts]),
            np.concatenate([p[2] for p in parts]),
            np.concatenate([p[3] for p in parts]),
            infos,
        )

    def sample(self, policy: Callable[[dict[str, np.ndarray]], Any], steps: int) -> dict[str, Any]:
        """Run ``policy`` actor-side for ``steps`` steps on every env (see the class docs)."""
        if steps < 1:
            raise _core.ConfigError(f"steps = {steps} must be >= 1")
        policy_ref = ray.put(policy)

        def rerun(k: int) -> dict[str, Any]:
            for _ in range(self.max_restarts + 1):
                self._reset_slot(k)
                try:
                    out: dict[str, Any] = ray.get(self.actors[k].sample.remote(policy_ref, steps))
                    return out
                except _ACTOR_LOST as e:
                    self._replace(k, e)
            raise RuntimeError(f"rollout actor {k} keeps dying in sample")

        parts = self._call_all("sample", lambda k: (policy_ref, steps), rerun)
        out: dict[str, Any] = {
            "obs": {key: np.concatenate([p["obs"][key] for p in parts], axis=1) for key in parts[0]["obs"]},
            "last_obs": self._cat_obs([p["last_obs"] for p in parts]),
        }
        for key in ("actions", "rewards", "terminations", "truncations", "autoreset"):
            out[key] = np.concatenate([p[key] for p in parts], axis=1)
        out["episodes"] = [ep for p in parts for ep in p["episodes"]]
        return out

    def _sizes(self) -> list[int]:
        return [self.envs_per_actor] * len(self.actors)

    @staticmethod
    def _cat_obs(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}

    def close(self) -> None:
        """Kill the actors."""
        for a in self.actors:
            _kill(a)
        self.actors = []

    def __enter__(self) -> RolloutPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
