"""Gymnasium environments backed by the Rust core: single envs (``gymnasium.Env``) and native
vector envs (``gymnasium.vector.VectorEnv``, NEXT_STEP autoreset), both thin wrappers over
:class:`gvln._core.VecEnv`."""

from __future__ import annotations

import json
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from gvln import _core

#: Actions of ``Discrete(4)``, in VLN-CE's order.
ACTIONS = ("STOP", "FORWARD", "LEFT", "RIGHT")

#: Upper bound of the PointNav goal distance in the observation space, metres.
MAX_GOAL_DISTANCE_M = 1000.0

_POINT_NAV_CAMERA_KEYS = ("depth_width_px", "depth_height_px", "depth_hfov_rad", "depth_far_m")


def config_json(kind: str, config: dict[str, Any]) -> str:
    """The JSON config of the Rust env from keyword arguments (``NavEnvConfig`` fields; for
    ``point_nav`` also the depth camera fields)."""
    if kind == "point_nav":
        top = {k: config[k] for k in _POINT_NAV_CAMERA_KEYS if k in config}
        nav = {k: v for k, v in config.items() if k not in _POINT_NAV_CAMERA_KEYS}
        return json.dumps({**top, "nav": nav})
    return json.dumps(config)


def _single_spaces(core: _core.VecEnv) -> spaces.Dict:
    h, w = core.image_shape
    depth = spaces.Box(0.0, core.max_depth_m, shape=(h, w, 1), dtype=np.float32)
    if core.kind == "nav":
        vocab = core.vocabulary or ["<pad>"]
        return spaces.Dict(
            {
                "rgb": spaces.Box(0, 255, shape=(h, w, 3), dtype=np.uint8),
                "depth": depth,
                "instruction": spaces.Box(0, len(vocab) - 1, shape=(core.num_tokens,), dtype=np.int64),
            }
        )
    # PointNav: depth flattened to a 1-D vector (row-major HxW) so SB3 takes it without remarks;
    # the goal distance bound is a generous 1 km (no house is that large), never clamped.
    return spaces.Dict(
        {
            "depth": spaces.Box(0.0, core.max_depth_m, shape=(h * w,), dtype=np.float32),
            "goal": spaces.Box(
                np.array([0.0, -np.pi], dtype=np.float32),
                np.array([MAX_GOAL_DISTANCE_M, np.pi], dtype=np.float32),
                dtype=np.float32,
            ),
        }
    )


def _obs_views(core: _core.VecEnv, views: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Batched observation views keyed like the observation space."""
    if core.kind == "nav":
        return {"rgb": views["rgb"], "depth": views["depth"], "instruction": views["instruction"]}
    n = views["depth"].shape[0]
    return {"depth": views["depth"].reshape(n, -1), "goal": views["goal"]}


class _GvlnEnvBase(gymnasium.Env[dict[str, np.ndarray], np.int64]):
    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 4}
    _kind = "nav"

    def __init__(self, render_mode: str | None = None, *, env_id: int = 0, copy: bool = True, **config: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise _core.ConfigError(f"render_mode {render_mode!r} is not one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.copy = copy
        self._core = _core.VecEnv(self._kind, 1, 1, env_id, config_json(self._kind, config))
        self._views = self._core.views()
        self._obs = {k: v[0] for k, v in _obs_views(self._core, self._views).items()}
        self.observation_space = _single_spaces(self._core)  # type: ignore[assignment]
        self.action_space = spaces.Discrete(4)  # type: ignore[assignment]
        self.vocabulary: list[str] | None = self._core.vocabulary
        self._actions = np.zeros(1, dtype=np.int64)
        self._has_reset = False

    def _observation(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._obs.items()} if self.copy else dict(self._obs)

    def _info(self) -> dict[str, Any]:
        v = self._views
        info: dict[str, Any] = dict(self._core.episode_info(0))
        info["env_id"] = int(v["env_id"][0])
        info["geodesic_distance"] = float(v["geodesic_distance"][0])
        info["collisions"] = int(v["collisions"][0])
        return info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        if options:
            raise _core.ConfigError(f"unknown reset options {sorted(options)}; this env takes none")
        self._core.reset(None, None if seed is None else [int(seed)])
        self._has_reset = True
        return self._observation(), self._info()

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        a = np.asarray(action)
        self._core.step(a.reshape(1) if a.ndim == 0 else a)
        v = self._views
        terminated, truncated = bool(v["terminated"][0]), bool(v["truncated"][0])
        info = self._info()
        if terminated or truncated:
            info["success"] = bool(v["success"][0])
            info["spl"] = float(v["spl"][0])
            metrics = self._core.episode_metrics(0)
            if metrics is not None:
                info["metrics"] = metrics
        return self._observation(), float(v["rewards"][0]), terminated, truncated, info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        if self.render_mode != "rgb_array":
            return None
        if self._core.has_rgb:
            return np.array(self._views["rgb"][0])
        depth = self._views["depth"][0, ..., 0]
        gray = (255.0 * np.clip(depth / self._core.max_depth_m, 0.0, 1.0)).astype(np.uint8)
        return np.repeat(gray[..., None], 3, axis=2)

    def ground_truth_actions(self) -> list[int]:
        """The oracle's primitive actions for the current episode (ends with STOP)."""
        return list(self._core.ground_truth_actions(0))

    def close(self) -> None:
        pass


class NavEnv(_GvlnEnvBase):
    """``gvln/Nav-v0``: VLN-CE primitive actions (``Discrete(4)``: STOP, FORWARD, LEFT, RIGHT);
    observations ``rgb`` (uint8 HxWx3 stitched), ``depth`` (float32 HxWx1, metres) and
    ``instruction`` (int64 token ids, padded with 0; ``self.vocabulary[id]`` is the word; the text is
    ``info["instruction"]``). Keyword arguments are ``NavEnvConfig`` fields (``task``, ``rig``,
    ``depth_noise``, ``split``, ``max_episode_steps``, ``reward``, ``max_instruction_tokens``,
    ``seed``, ``houses``, ...)."""

    _kind = "nav"


class PointNavEnv(_GvlnEnvBase):
    """``gvln/PointNav-v0``: the same world and reward with observations ``depth`` (float32, the
    row-major flattened HxW depth image in metres of one forward camera, default 128x128) and
    ``goal`` (``[distance_m, heading_rad]`` to the goal, relative to the agent)."""

    _kind = "point_nav"


class GvlnVectorEnv(VectorEnv[dict[str, np.ndarray], np.ndarray, np.ndarray]):
    """A native vector env: ``num_envs`` Rust envs stepped in parallel on a thread pool.
    Observations are views on preallocated buffers (rewritten by the next ``step``/``reset``)
    unless ``copy=True``. Autoreset: NEXT_STEP. ``reset(options={"reset_mask": mask})`` resets only
    the masked envs. ``infos`` hold ``env_id``, ``geodesic_distance``, ``collisions`` every step,
    and ``success``/``spl`` (with ``_success``/``_spl`` masks) where an episode ended."""

    metadata: dict[str, Any] = {
        "render_modes": ["rgb_array"],
        "render_fps": 4,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    _kind = "nav"

    def __init__(
        self,
        num_envs: int = 1,
        *,
        num_threads: int = 0,
        copy: bool = False,
        render_mode: str | None = None,
        **config: Any,
    ) -> None:
        self.num_envs = int(num_envs)
        self.copy = copy
        self.render_mode = render_mode
        self._core = _core.VecEnv(self._kind, self.num_envs, num_threads, 0, config_json(self._kind, config))
        self._views = self._core.views()
        self._obs = _obs_views(self._core, self._views)
        self.single_observation_space = _single_spaces(self._core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.single_action_space = spaces.Discrete(4)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.vocabulary: list[str] | None = self._core.vocabulary

    def _observation(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._obs.items()} if self.copy else dict(self._obs)

    def _infos(self) -> dict[str, Any]:
        v = self._views
        done = v["terminated"] | v["truncated"]
        infos: dict[str, Any] = {
            "env_id": v["env_id"].copy(),
            "_env_id": np.ones(self.num_envs, dtype=bool),
            "geodesic_distance": v["geodesic_distance"].copy(),
            "_geodesic_distance": np.ones(self.num_envs, dtype=bool),
            "collisions": v["collisions"].copy(),
            "_collisions": np.ones(self.num_envs, dtype=bool),
        }
        if done.any():
            infos["success"] = v["success"].copy()
            infos["_success"] = done.copy()
            infos["spl"] = np.where(done, v["spl"], 0.0)
            infos["_spl"] = done.copy()
        reset = v["was_reset"]
        if reset.any():
            ids = np.full(self.num_envs, None, dtype=object)
            texts = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(reset):
                info = self._core.episode_info(int(i))
                ids[i], texts[i] = info.get("episode_id"), info.get("instruction")
            infos["episode_id"], infos["_episode_id"] = ids, reset.copy()
            infos["instruction"], infos["_instruction"] = texts, reset.copy()
        return infos

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed if seed is None or isinstance(seed, int) else int(seed[0]))
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise _core.ConfigError(f"unknown reset options {sorted(options)}; only 'reset_mask' is supported")
        seeds: list[int] | None
        if seed is None:
            seeds = None
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = [int(s) for s in seed]
        self._core.reset(mask, seeds)
        return self._observation(), self._infos()

    def step(
        self, actions: np.ndarray
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        self._core.step(actions)
        v = self._views
        rewards = v["rewards"].astype(np.float64)
        term, trunc = v["terminated"], v["truncated"]
        if self.copy:
            term, trunc = term.copy(), trunc.copy()
        return self._observation(), rewards, term, trunc, self._infos()

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode != "rgb_array":
            return None
        if self._core.has_rgb:
            return tuple(np.array(x) for x in self._views["rgb"])
        return tuple(np.array(x[..., 0]) for x in self._views["depth"])

    def close_extras(self, **kwargs: Any) -> None:
        pass


class NavVectorEnv(GvlnVectorEnv):
    """Vector entry point of ``gvln/Nav-v0``."""

    _kind = "nav"


class PointNavVectorEnv(GvlnVectorEnv):
    """Vector entry point of ``gvln/PointNav-v0``."""

    _kind = "point_nav"
