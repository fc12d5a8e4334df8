"""Gymnasium environments backed by the Rust core: single envs (``gymnasium.Env``) and native
vector envs (``gymnasium.vector.VectorEnv``, NEXT_STEP autoreset), both thin wrappers over
:class:`gvln._core.VecEnv`."""

from __future__ import annotations

import json
import string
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


def _check_finite(value: Any, path: str) -> None:
    """A ``ConfigError`` naming the first NaN or infinite float in a config (JSON has no such
    numbers, so the core would only report a column of the text)."""
    if isinstance(value, float | np.floating) and not np.isfinite(value):
        raise _core.ConfigError(f"{path} must be finite, found {value}")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(v, f"{path}.{k}" if path else str(k))
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            _check_finite(v, f"{path}[{i}]")


def _to_json(doc: dict[str, Any]) -> str:
    _check_finite(doc, "")
    return json.dumps(doc)


def config_json(kind: str, config: dict[str, Any]) -> str:
    """The JSON config of the Rust env from keyword arguments (``NavEnvConfig`` fields; for
    ``point_nav`` also the depth camera fields)."""
    if kind == "point_nav":
        top = {k: config[k] for k in _POINT_NAV_CAMERA_KEYS if k in config}
        nav = {k: v for k, v in config.items() if k not in _POINT_NAV_CAMERA_KEYS}
        return _to_json({**top, "nav": nav})
    return _to_json(config)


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


#: Seeds are unsigned 64-bit in the core.
_SEED_END = 2**64
#: Most worker threads a pool takes (as ``--threads`` on the command line; the core's constant).
MAX_THREADS: int = _core.MAX_THREADS


def _u64(x: Any, what: str = "seed") -> int:
    """``x`` as a core unsigned 64-bit argument (a seed, a count): an int (numpy integers included)
    in [0, 2**64); else a ``ConfigError`` naming it (a negative or huge int would otherwise surface
    as a builtin ``OverflowError``)."""
    if isinstance(x, bool) or not isinstance(x, int | np.integer):
        raise _core.ConfigError(f"{what} must be an int, found {x!r}")
    v = int(x)
    if not 0 <= v < _SEED_END:
        raise _core.ConfigError(f"{what} = {v} is outside [0, 2**64)")
    return v


def _num_threads(x: Any) -> int:
    """``num_threads``: 0 (all cores) to :data:`MAX_THREADS`; else a ``ConfigError``."""
    if isinstance(x, bool) or not isinstance(x, int | np.integer) or not 0 <= int(x) <= MAX_THREADS:
        raise _core.ConfigError(f"num_threads must be an int in 0..={MAX_THREADS} (0 = all cores), found {x!r}")
    return int(x)


def _seed_list(seed: Any, n: int) -> list[int] | None:
    """The per-env seeds of a vector reset: None, ``seed + i`` for an int, or a list of n seeds."""
    if seed is None:
        return None
    if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
        return [_u64(int(seed) + i, f"seed + {i}") for i in range(n)]
    return [_u64(s, f"seed[{i}]") for i, s in enumerate(seed)]


def _first_seed(seed: Any) -> int | None:
    """The seed gymnasium's ``reset`` bookkeeping gets: None, an int (numpy integers included) or the
    first of a list; anything else is a ``ConfigError`` naming it."""
    if seed is None:
        return None
    if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
        return _u64(seed)
    if isinstance(seed, list | tuple | np.ndarray) and len(seed) > 0:
        return _u64(seed[0], "seed[0]")
    raise _core.ConfigError(f"seed must be an int, a list of ints or None, found {seed!r}")


def _depth_frame(depth: np.ndarray, max_depth_m: float) -> np.ndarray:
    """An ``rgb_array`` frame (uint8 HxWx3, grey) of a depth image: black near, white at the range."""
    gray = (255.0 * np.clip(depth / max_depth_m, 0.0, 1.0)).astype(np.uint8)
    return np.repeat(gray[..., None], 3, axis=2)


def _check_not_over(episode_over: bool) -> None:
    # the batch underneath autoresets on the next step (gymnasium's NEXT_STEP); a single env must
    # not: that step's action would be dropped and a new episode begun without a reset()
    if episode_over:
        raise _core.InvalidInputError("the episode has ended (terminated or truncated): call reset() before step()")


def _check_render_mode(render_mode: str | None, metadata: dict[str, Any]) -> None:
    if render_mode is not None and render_mode not in metadata["render_modes"]:
        raise _core.ConfigError(f"render_mode {render_mode!r} is not one of {metadata['render_modes']}")


class _GvlnEnvBase(gymnasium.Env[dict[str, np.ndarray], np.int64]):
    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 4}
    _kind = "nav"

    def __init__(self, render_mode: str | None = None, *, env_id: int = 0, copy: bool = True, **config: Any) -> None:
        _check_render_mode(render_mode, self.metadata)
        self.render_mode = render_mode
        self.copy = copy
        self._core = _core.VecEnv(self._kind, 1, 1, env_id, config_json(self._kind, config))
        self._views = self._core.views()
        self._obs = {k: v[0] for k, v in _obs_views(self._core, self._views).items()}
        self.observation_space = _single_spaces(self._core)  # type: ignore[assignment]
        self.action_space = spaces.Discrete(4)  # type: ignore[assignment]
        self.vocabulary: list[str] | None = self._core.vocabulary
        self._actions = np.zeros(1, dtype=np.int64)
        self._episode_over = False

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
        self._core.reset(None, None if seed is None else [_u64(seed)])
        self._episode_over = False
        return self._observation(), self._info()

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        _check_not_over(self._episode_over)
        a = np.asarray(action)
        self._core.step(a.reshape(1) if a.ndim == 0 else a)
        v = self._views
        terminated, truncated = bool(v["terminated"][0]), bool(v["truncated"][0])
        self._episode_over = terminated or truncated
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
        return _depth_frame(self._views["depth"][0, ..., 0], self._core.max_depth_m)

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
    """A native vector env: ``num_envs`` Rust envs stepped in parallel on a pool of ``num_threads``
    threads (0 = all cores); each env's camera panels render as tasks of their own, so even one env
    uses the pool, and the results are the same bits for any thread count. Observations are views
    on preallocated buffers (rewritten by the next ``step``/``reset``) unless ``copy=True``.
    Autoreset: NEXT_STEP. ``reset(options={"reset_mask": mask})`` resets only the masked envs.
    ``infos`` hold ``env_id``, ``geodesic_distance``, ``collisions`` every step
    (``info_level="minimal"`` leaves these per-step arrays out), and ``success``/``spl`` (with
    ``_success``/``_spl`` masks) where an episode ended, ``episode_id``/``instruction`` where one
    started. ``env_id`` and the all-true masks are shared read-only arrays (they never change)."""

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
        info_level: str = "full",
        **config: Any,
    ) -> None:
        if info_level not in ("full", "minimal"):
            raise _core.ConfigError(f"info_level {info_level!r} is not 'full' or 'minimal'")
        _check_render_mode(render_mode, self.metadata)
        if int(num_envs) < 1:
            raise _core.ConfigError(f"num_envs must be >= 1, found {num_envs}")
        self.num_envs = int(num_envs)
        self.copy = copy
        self.render_mode = render_mode
        self.info_level = info_level
        threads = _num_threads(num_threads)
        self._core = _core.VecEnv(self._kind, self.num_envs, threads, 0, config_json(self._kind, config))
        self._views = self._core.views()
        self._obs = _obs_views(self._core, self._views)
        self.single_observation_space = _single_spaces(self._core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.single_action_space = spaces.Discrete(4)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.vocabulary: list[str] | None = self._core.vocabulary
        # constant parts of every infos dict, built once (read-only: shared by all steps)
        self._all = np.ones(self.num_envs, dtype=bool)
        self._env_ids = self._views["env_id"].copy()
        for a in (self._all, self._env_ids):
            a.flags.writeable = False

    def _observation(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._obs.items()} if self.copy else dict(self._obs)

    def _infos(self, any_done: bool, any_reset: bool) -> dict[str, Any]:
        v = self._views
        infos: dict[str, Any] = {}
        if self.info_level == "full":
            infos["env_id"], infos["_env_id"] = self._env_ids, self._all
            infos["geodesic_distance"], infos["_geodesic_distance"] = v["geodesic_distance"].copy(), self._all
            infos["collisions"], infos["_collisions"] = v["collisions"].copy(), self._all
        if any_done:
            done = v["terminated"] | v["truncated"]
            infos["success"] = v["success"].copy()
            infos["_success"] = done.copy()
            infos["spl"] = np.where(done, v["spl"], 0.0)
            infos["_spl"] = done.copy()
        reset = v["was_reset"]
        if any_reset:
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
        super().reset(seed=_first_seed(seed))
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise _core.ConfigError(f"unknown reset options {sorted(options)}; only 'reset_mask' is supported")
        seeds = _seed_list(seed, self.num_envs)
        flags = self._core.reset(mask, seeds)
        return self._observation(), self._infos(*flags)

    def step(
        self, actions: np.ndarray
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        flags = self._core.step(actions)
        v = self._views
        rewards = v["rewards"].astype(np.float64)
        # the flags are always fresh arrays (a few bytes): a caller keeping last step's flags must not
        # see them change, as with gymnasium's own vector envs; only observations are views
        term, trunc = v["terminated"].copy(), v["truncated"].copy()
        return self._observation(), rewards, term, trunc, self._infos(*flags)

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode != "rgb_array":
            return None
        if self._core.has_rgb:
            return tuple(np.array(x) for x in self._views["rgb"])
        return tuple(_depth_frame(x[..., 0], self._core.max_depth_m) for x in self._views["depth"])

    def close_extras(self, **kwargs: Any) -> None:
        pass


class NavVectorEnv(GvlnVectorEnv):
    """Vector entry point of ``gvln/Nav-v0``."""

    _kind = "nav"


class PointNavVectorEnv(GvlnVectorEnv):
    """Vector entry point of ``gvln/PointNav-v0``."""

    _kind = "point_nav"


# ---------------------------------------------------------------------------------------------
# High-level envs: gvln/PixelGoal-v0 (structured MOVE / TURN / STOP) and gvln/Grounded-v0 (text)

#: Kinds of the PixelGoal ``kind`` action part, in order.
PIXEL_GOAL_KINDS = ("MOVE", "TURN", "STOP")
#: Directions of the PixelGoal ``direction`` action part, in order.
PIXEL_GOAL_DIRECTIONS = ("left", "right")
#: Longest text a ``gvln/Grounded-v0`` action space admits (the env itself accepts any str).
GROUNDED_MAX_TEXT = 8192
#: The ``Text`` charset of Grounded actions: printable ASCII (tags, JSON, brackets, digits) plus
#: whitespace and newlines.
GROUNDED_CHARSET = string.printable

_DECISION_SECTIONS = ("executor", "gear", "motion_tolerances", "oracle")


def decision_config_json(kind: str, config: dict[str, Any]) -> str:
    """The JSON config of a high-level Rust env from keyword arguments: ``NavEnvConfig`` fields at
    the top level, plus the sections ``executor`` (and for ``grounded``: ``gear``,
    ``motion_tolerances``, ``oracle``) as dicts. A grounded ``oracle`` dict that does not set
    ``front_panel_moves`` keeps the grounded default (on; the Rust config applies it)."""
    sections = _DECISION_SECTIONS if kind == "grounded" else ("executor",)
    top = {k: config[k] for k in sections if k in config}
    nav = {k: v for k, v in config.items() if k not in sections}
    return _to_json({**top, "nav": nav})


def _decision_obs_space(core: _core.DecisionVecEnv) -> spaces.Dict:
    h, w = core.image_shape
    vocab = core.vocabulary or ["<pad>"]
    return spaces.Dict(
        {
            "rgb": spaces.Box(0, 255, shape=(h, w, 3), dtype=np.uint8),
            "depth": spaces.Box(0.0, core.max_depth_m, shape=(h, w, 1), dtype=np.float32),
            "instruction": spaces.Box(0, len(vocab) - 1, shape=(core.num_tokens,), dtype=np.int64),
        }
    )


def pixel_goal_action_space() -> spaces.Dict:
    """``Dict(kind=Discrete(3) MOVE/TURN/STOP, direction=Discrete(2) left/right, point=Box int64
    [0, 1000]^2)``: normalized coordinates over the whole stitched image, x then y."""
    return spaces.Dict(
        {
            "kind": spaces.Discrete(3),
            "direction": spaces.Discrete(2),
            "point": spaces.Box(0, 1000, shape=(2,), dtype=np.int64),
        }
    )


def grounded_action_space() -> spaces.Text:
    """``Text(max_length=8192, min_length=0, charset=printable ASCII)``."""
    return spaces.Text(GROUNDED_MAX_TEXT, min_length=0, charset=GROUNDED_CHARSET)


_PIXEL_KEYS = ("kind", "direction", "point")


def _check_pixel_keys(action: dict[str, Any], where: str) -> None:
    unknown = set(action) - set(_PIXEL_KEYS)
    if unknown:
        raise _core.ShapeError(
            f"{where} has unknown keys {sorted(unknown)}; a PixelGoal action has kind, direction, point"
        )


def _int_part(x: Any, what: str) -> np.ndarray:
    """``x`` as int64, refusing floats (a cast would turn kind 1.9 into TURN and NaN into a huge int)."""
    a = np.asarray(x)
    if a.dtype.kind not in "iu":
        raise _core.ShapeError(f"{what} must be integers, found dtype {a.dtype}: {x!r}")
    return a.astype(np.int64, copy=False)


def _pixel_parts(actions: Any, n: int) -> tuple[Any, Any, Any]:
    """``(kind, direction, point)`` arrays of a batched Dict action, or of a list of n dicts."""
    if isinstance(actions, dict):
        _check_pixel_keys(actions, "the action dict")
        missing = set(_PIXEL_KEYS) - set(actions)
        if missing:
            raise _core.ShapeError(f"the batched action dict lacks {sorted(missing)}")
        return tuple(_int_part(actions[k], k) for k in _PIXEL_KEYS)  # type: ignore[return-value]
    seq = list(actions)
    if len(seq) != n or not all(isinstance(a, dict) for a in seq):
        raise _core.ShapeError(
            f"actions must be a dict of batched arrays (kind, direction, point) or a list of {n} dicts"
        )
    for i, a in enumerate(seq):
        _check_pixel_keys(a, f"actions[{i}]")
        if "kind" not in a:
            raise _core.ShapeError(f"actions[{i}] lacks 'kind'")
    kind = np.zeros(n, dtype=np.int64)
    direction = np.zeros(n, dtype=np.int64)
    point = np.zeros((n, 2), dtype=np.int64)
    for i, a in enumerate(seq):
        kind[i] = _int_part(a["kind"], f"actions[{i}]['kind']")
        direction[i] = _int_part(a.get("direction", 0), f"actions[{i}]['direction']")
        p = _int_part(a.get("point", (0, 0)), f"actions[{i}]['point']")
        if p.shape != (2,):
            raise _core.ShapeError(f"actions[{i}]['point'] has shape {p.shape}, expected (2,)")
        point[i] = p
    return kind, direction, point


def _utf8(text: str, what: str) -> str:
    """``text`` if it can cross into the core (valid Unicode); a lone surrogate, which no tokenizer
    decodes to, is an ``InvalidInputError`` naming its position (not a shape error)."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as e:
        raise _core.InvalidInputError(
            f"{what} is not valid Unicode: {e.reason} {text[e.start : e.end]!r} at index {e.start}"
        ) from None
    return text


def _texts(actions: Any, n: int) -> list[str]:
    if isinstance(actions, str):
        actions = [actions]
    seq = list(actions)
    if len(seq) != n or not all(isinstance(t, str) for t in seq):
        raise _core.ShapeError(f"actions must be a sequence of {n} str (one model output per env)")
    return [_utf8(t, f"action {i}") for i, t in enumerate(seq)]


class _DecisionEnvBase(gymnasium.Env[dict[str, np.ndarray], Any]):
    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 2}
    _kind = "pixel_goal"

    def __init__(self, render_mode: str | None = None, *, env_id: int = 0, copy: bool = True, **config: Any) -> None:
        _check_render_mode(render_mode, self.metadata)
        self.render_mode = render_mode
        self.copy = copy
        self._core = _core.DecisionVecEnv(self._kind, 1, 1, env_id, decision_config_json(self._kind, config))
        self._views = self._core.views()
        self._obs = {k: self._views[k][0] for k in ("rgb", "depth", "instruction")}
        self.observation_space = _decision_obs_space(self._core)  # type: ignore[assignment]
        self.vocabulary: list[str] = self._core.vocabulary
        self._episode_over = False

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
        self._core.reset(None, None if seed is None else [_u64(seed)])
        self._episode_over = False
        return self._observation(), self._info()

    def _step_core(self, action: Any) -> None:
        raise NotImplementedError

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        _check_not_over(self._episode_over)
        self._step_core(action)
        v = self._views
        terminated, truncated = bool(v["terminated"][0]), bool(v["truncated"][0])
        self._episode_over = terminated or truncated
        info = self._info()
        info["decision"] = self._core.decision_info(0)
        if self._kind == "grounded":
            info["gear"] = self._core.gear_info(0)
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
        return np.array(self._views["rgb"][0])

    def close(self) -> None:
        pass


class PixelGoalEnv(_DecisionEnvBase):
    """``gvln/PixelGoal-v0``: one step is one high-level decision executed by the low-level
    executor (A* on the local depth map, pure pursuit; TURN = 90° in place). The action is a
    ``Dict``: ``kind`` (0 MOVE, 1 TURN, 2 STOP), ``direction`` (TURN: 0 left, 1 right), ``point``
    (MOVE: the pixel goal, normalized ``[x, y]`` in [0, 1000] over the stitched image). Observations
    are Nav-v0's (stitched ``rgb``, ``depth``, ``instruction`` tokens). Reward over the executed
    motion: ``progress_weight * (d_before - d_after) + slack_per_step * primitive_steps`` plus
    ``success_bonus`` on a STOP within the success distance. ``max_episode_steps`` counts primitive
    steps (a decision moving nothing consumes one). ``info["decision"]`` describes the motion.
    Keyword arguments: ``NavEnvConfig`` fields and ``executor`` (an ``ExecutorConfig`` dict)."""

    _kind = "pixel_goal"

    def __init__(self, render_mode: str | None = None, *, env_id: int = 0, copy: bool = True, **config: Any) -> None:
        super().__init__(render_mode, env_id=env_id, copy=copy, **config)
        self.action_space = pixel_goal_action_space()  # type: ignore[assignment]

    def _step_core(self, action: Any) -> None:
        if not isinstance(action, dict):
            raise _core.ShapeError(f"a PixelGoal action is a dict with kind, direction, point; got {type(action)}")
        missing = set(_PIXEL_KEYS) - set(action)
        if missing:
            raise _core.ShapeError(f"the action dict lacks {sorted(missing)}")
        _check_pixel_keys(action, "the action dict")
        point = _int_part(action["point"], "point")
        if point.shape != (2,):
            raise _core.ShapeError(f"point has shape {point.shape}, expected (2,)")
        self._core.step_pixel(
            _int_part(action["kind"], "kind").reshape(1),
            _int_part(action["direction"], "direction").reshape(1),
            point.reshape(1, 2),
        )


class GroundedEnv(_DecisionEnvBase):
    """``gvln/Grounded-v0``: the action is the model's raw output (``<think>...</think>`` + one
    JSON object, the protocol of the system prompt). The env parses it strictly, scores it with
    GEAR at the live state (the anchor: current stitched RGB-D, true pose, reference route, the
    pixel oracle's gold decision) and executes it. The reward is the GEAR total R_t;
    ``info["gear"]`` holds every term, ``invalid_reason`` and ``anchor_retained``: False at a state
    whose gold target cell GEAR's retention rule drops (V = 1, Q ≥ 0.80 in the paper; mask such
    rewards to train on retained anchors only), None after a malformed output. A malformed output gets R_invalid =
    -1, moves nothing (one idle primitive step of the budget) and never raises.
    :meth:`prompt` gives the chat messages of the current decision, :meth:`gold_text` the oracle's
    answer. Keyword arguments: ``NavEnvConfig`` fields, ``executor``, ``gear`` (``GearConfig``),
    ``motion_tolerances``, ``oracle`` (``PixelOracleConfig``). The gold MOVE targets lie in the
    front panel (``oracle={"front_panel_moves": True}``, the default here), where GEAR looks for a
    gold MOVE's target, so the gold never scores as a hallucination."""

    _kind = "grounded"

    def __init__(self, render_mode: str | None = None, *, env_id: int = 0, copy: bool = True, **config: Any) -> None:
        super().__init__(render_mode, env_id=env_id, copy=copy, **config)
        self.action_space = grounded_action_space()  # type: ignore[assignment]

    def _step_core(self, action: Any) -> None:
        if not isinstance(action, str):
            raise _core.ShapeError(f"a Grounded action is the model's text (str), got {type(action).__name__}")
        self._core.step_text([_utf8(action, "the action")])

    def prompt(self) -> list[dict[str, Any]]:
        """The OpenAI chat messages of the current decision (the stitched image as a PNG data URL)."""
        return list(json.loads(self._core.prompt_json(0)))

    def gold_text(self) -> str:
        """The pixel oracle's output at the current state (a valid protocol text)."""
        return self._core.gold_text(0)


class DecisionVectorEnv(VectorEnv[dict[str, np.ndarray], Any, np.ndarray]):
    """Native vector env over high-level Rust envs (NEXT_STEP autoreset, ``reset_mask``, views
    unless ``copy=True``). ``infos`` as :class:`GvlnVectorEnv`'s plus ``decision`` (object array of
    per-env dicts) and, for Grounded, ``gear`` (per-env reward breakdowns), masked by ``_decision``
    / ``_gear`` where the env stepped (not autoreset)."""

    metadata: dict[str, Any] = {
        "render_modes": ["rgb_array"],
        "render_fps": 2,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    _kind = "pixel_goal"

    def __init__(
        self,
        num_envs: int = 1,
        *,
        num_threads: int = 0,
        copy: bool = False,
        render_mode: str | None = None,
        **config: Any,
    ) -> None:
        _check_render_mode(render_mode, self.metadata)
        if int(num_envs) < 1:
            raise _core.ConfigError(f"num_envs must be >= 1, found {num_envs}")
        self.num_envs = int(num_envs)
        self.copy = copy
        self.render_mode = render_mode
        self._core = _core.DecisionVecEnv(
            self._kind, self.num_envs, _num_threads(num_threads), 0, decision_config_json(self._kind, config)
        )
        self._views = self._core.views()
        self._obs = {k: self._views[k] for k in ("rgb", "depth", "instruction")}
        self.single_observation_space = _decision_obs_space(self._core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.single_action_space = pixel_goal_action_space() if self._kind == "pixel_goal" else grounded_action_space()
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.vocabulary: list[str] = self._core.vocabulary
        self._all = np.ones(self.num_envs, dtype=bool)

    def _observation(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._obs.items()} if self.copy else dict(self._obs)

    def _infos(self, stepped: bool) -> dict[str, Any]:
        v = self._views
        n = self.num_envs
        done = v["terminated"] | v["truncated"]
        infos: dict[str, Any] = {
            "env_id": v["env_id"].copy(),
            "_env_id": self._all.copy(),
            "geodesic_distance": v["geodesic_distance"].copy(),
            "_geodesic_distance": self._all.copy(),
            "collisions": v["collisions"].copy(),
            "_collisions": self._all.copy(),
        }
        if done.any():
            infos["success"], infos["_success"] = v["success"].copy(), done.copy()
            infos["spl"], infos["_spl"] = np.where(done, v["spl"], 0.0), done.copy()
        reset = v["was_reset"]
        if stepped:
            moved = ~reset
            dec = np.full(n, None, dtype=object)
            gear = np.full(n, None, dtype=object)
            for i in np.flatnonzero(moved):
                dec[i] = self._core.decision_info(int(i))
                if self._kind == "grounded":
                    gear[i] = self._core.gear_info(int(i))
            infos["decision"], infos["_decision"] = dec, moved.copy()
            if self._kind == "grounded":
                infos["gear"], infos["_gear"] = gear, moved.copy()
        if reset.any():
            ids = np.full(n, None, dtype=object)
            texts = np.full(n, None, dtype=object)
            for i in np.flatnonzero(reset):
                info = self._core.episode_info(int(i))
                ids[i], texts[i] = info.get("episode_id"), info.get("instruction")
            infos["episode_id"], infos["_episode_id"] = ids, reset.copy()
            infos["instruction"], infos["_instruction"] = texts, reset.copy()
        return infos

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=_first_seed(seed))
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise _core.ConfigError(f"unknown reset options {sorted(options)}; only 'reset_mask' is supported")
        seeds = _seed_list(seed, self.num_envs)
        self._core.reset(mask, seeds)
        return self._observation(), self._infos(stepped=False)

    def step(self, actions: Any) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if self._kind == "pixel_goal":
            self._core.step_pixel(*_pixel_parts(actions, self.num_envs))
        else:
            self._core.step_text(_texts(actions, self.num_envs))
        v = self._views
        rewards = v["rewards"].astype(np.float64)
        # the flags are always fresh arrays (a few bytes): a caller keeping last step's flags must not
        # see them change, as with gymnasium's own vector envs; only observations are views
        term, trunc = v["terminated"].copy(), v["truncated"].copy()
        return self._observation(), rewards, term, trunc, self._infos(stepped=True)

    def prompts(self) -> list[list[dict[str, Any]]]:
        """Grounded only: the chat messages of every env's current decision."""
        return [list(json.loads(self._core.prompt_json(i))) for i in range(self.num_envs)]

    def gold_texts(self) -> list[str]:
        """Grounded only: the pixel oracle's output at every env's current state."""
        return [self._core.gold_text(i) for i in range(self.num_envs)]

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode != "rgb_array":
            return None
        return tuple(np.array(x) for x in self._views["rgb"])

    def close_extras(self, **kwargs: Any) -> None:
        pass


class PixelGoalVectorEnv(DecisionVectorEnv):
    """Vector entry point of ``gvln/PixelGoal-v0``."""

    _kind = "pixel_goal"


class GroundedVectorEnv(DecisionVectorEnv):
    """Vector entry point of ``gvln/Grounded-v0``: ``step`` takes a sequence of ``num_envs`` str."""

    _kind = "grounded"


class GearAnchorsVectorEnv(VectorEnv[dict[str, np.ndarray], Any, np.ndarray]):
    """``gvln/GearAnchors-v0`` (vector entry point only): each sub-env holds one GEAR anchor, a
    one-step bandit for GRPO sampling loops. ``reset()`` returns ``obs = {"image": [N, H, W, 3]
    uint8, "anchor_index": [N] int64}`` and ``infos["prompt"]`` (N chat-message lists),
    ``infos["images"]`` (N lists of the prompt's images in order: up to 3 context images of earlier
    decisions, then the current view) and ``infos["anchor_id"]``. ``step(completions)`` takes G
    completions per anchor (a list of N lists of str) and returns ``(next_obs, rewards [N, G],
    terminations (all True), truncations, infos)`` with ``infos["breakdowns"]`` (N lists of G
    dicts), ``infos["advantages"]`` ([N, G], GEAR's group-relative advantages) and the next
    anchors' prompts. Built by :class:`gvln.gear.GearAnchors` (see it for the arguments)."""

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        from gvln.gear import GearAnchors

        self.num_envs = int(num_envs)
        self.render_mode = None
        self.anchors = GearAnchors(self.num_envs, **kwargs)
        h, w = self.anchors.image_shape
        m = len(self.anchors.set)
        self.single_observation_space = spaces.Dict(
            {
                "image": spaces.Box(0, 255, shape=(h, w, 3), dtype=np.uint8),
                "anchor_index": spaces.Discrete(m),
            }
        )
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.single_action_space = spaces.Sequence(grounded_action_space())
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    def _obs_infos(self, prompts: list[dict[str, Any]]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        obs = {
            "image": np.stack([p["images"][-1] for p in prompts]),
            "anchor_index": np.array([p["anchor_index"] for p in prompts], dtype=np.int64),
        }
        infos = {
            "prompt": [p["messages"] for p in prompts],
            "images": [p["images"] for p in prompts],
            "anchor_id": [p["anchor_id"] for p in prompts],
        }
        return obs, infos

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        if options:
            raise _core.ConfigError(f"unknown reset options {sorted(options)}; this env takes none")
        s = _first_seed(seed)
        super().reset(seed=s)
        return self._obs_infos(self.anchors.reset(seed=s))

    def step(self, actions: Any) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        rewards, breakdowns, advantages = self.anchors.step(actions)
        obs, infos = self._obs_infos(self.anchors.prompts())
        infos["breakdowns"], infos["advantages"] = breakdowns, advantages
        n = self.num_envs
        return obs, rewards, np.ones(n, dtype=bool), np.zeros(n, dtype=bool), infos

    def close_extras(self, **kwargs: Any) -> None:
        pass
