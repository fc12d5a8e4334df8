"""A Stable-Baselines3 ``VecEnv`` over the Rust batch (SB3 uses its own VecEnv API, not
gymnasium's): same-step reset, ``infos[i]["terminal_observation"]`` and
``infos[i]["TimeLimit.truncated"]``, as SB3's ``DummyVecEnv`` does."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

from gvln import _core
from gvln.envs import _num_threads, _obs_views, _single_spaces, _u64, config_json

#: Per-env methods of the Rust batch that ``env_method`` forwards with the env index.
_PER_ENV_METHODS = ("ground_truth_actions", "episode_info", "episode_metrics")


class GvlnSB3VecEnv(VecEnv):
    """``num_envs`` Rust envs of ``kind`` (``"nav"`` or ``"point_nav"``) for SB3.

    ``GvlnSB3VecEnv("point_nav", num_envs=8, houses=16)``; keyword arguments are the env config
    (see :class:`gvln.NavEnv`). Observations are copies (SB3's buffers keep references)."""

    def __init__(self, kind: str = "point_nav", num_envs: int = 1, *, num_threads: int = 0, **config: Any) -> None:
        self.render_mode: str | None = None
        self._core = _core.VecEnv(kind, int(num_envs), _num_threads(num_threads), 0, config_json(kind, config))
        self._views = self._core.views()
        self._obs = _obs_views(self._core, self._views)
        self._actions: np.ndarray | None = None
        super().__init__(int(num_envs), _single_spaces(self._core), gymnasium.spaces.Discrete(4))

    def _obs_copy(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._obs.items()}

    def reset(self) -> VecEnvObs:
        # SB3's set_options() feeds the next reset; this env takes no reset options (the gymnasium
        # envs reject unknown ones too), so say so instead of dropping them
        given = sorted({k for o in self._options for k in (o or {})})
        if given:
            self._reset_options()
            raise _core.ConfigError(f"unknown reset options {given}; GvlnSB3VecEnv takes none")
        seeds = (
            None
            if all(s is None for s in self._seeds)
            else [_u64(s or 0, f"seed of env {i}") for i, s in enumerate(self._seeds)]
        )
        self._core.reset(None, seeds)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [dict(self._core.episode_info(i)) for i in range(self.num_envs)]
        return self._obs_copy()

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions)
        # a cast would turn 0.9 into STOP: float actions are refused, as the gymnasium envs do
        if a.dtype.kind not in "iu":
            raise _core.ShapeError(f"actions must be integers (Discrete(4)), found dtype {a.dtype}")
        if a.size != self.num_envs:
            raise _core.ShapeError(f"actions has shape {a.shape}, expected ({self.num_envs},): one per env")
        self._actions = a.reshape(self.num_envs).astype(np.int64, copy=False)

    def step_wait(self) -> VecEnvStepReturn:
        actions, self._actions = self._actions, None
        if actions is None:
            raise _core.InvalidInputError("step_wait without step_async")
        self._core.step(actions)
        v = self._views
        rewards = v["rewards"].astype(np.float32)
        terminated, truncated = v["terminated"].copy(), v["truncated"].copy()
        dones = terminated | truncated
        obs = self._obs_copy()
        infos: list[dict[str, Any]] = []
        for i in range(self.num_envs):
            info: dict[str, Any] = {
                "env_id": int(v["env_id"][i]),
                "geodesic_distance": float(v["geodesic_distance"][i]),
                "collisions": int(v["collisions"][i]),
                "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
            }
            if dones[i]:
                info["terminal_observation"] = {k: x[i].copy() for k, x in obs.items()}
                info["success"] = bool(v["success"][i])
                info["spl"] = float(v["spl"][i])
            infos.append(info)
        if dones.any():
            # same-step reset: the returned observation of a finished env is its reset observation
            self._core.reset(dones, None)
            for i in (int(j) for j in np.flatnonzero(dones)):
                self.reset_infos[i] = dict(self._core.episode_info(i))
                for k, x in self._obs.items():
                    obs[k][i] = x[i]
        return obs, rewards, dones, infos

    def close(self) -> None:
        pass

    def _indices(self, indices: VecEnvIndices) -> Iterable[int]:
        return self._get_indices(indices)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        # one Python object stands for every env, so attributes are shared
        setattr(self, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        if method_name in _PER_ENV_METHODS:
            fn = getattr(self._core, method_name)
            return [fn(i, *method_args, **method_kwargs) for i in self._indices(indices)]
        fn = getattr(self, method_name)
        return [fn(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gymnasium.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self._core.has_rgb:
            return [np.array(x) for x in self._views["rgb"]]
        return [None for _ in range(self.num_envs)]
