"""Type stubs of the native module ``gvln._core`` (checked by ``python -m mypy.stubtest gvln._core``)."""

import os
from collections.abc import Callable
from typing import Any, final

import numpy as np

__all__ = [
    "ConfigError",
    "GvlnError",
    "GvlnIOError",
    "InvalidInputError",
    "PanicError",
    "ShapeError",
    "SimulationError",
    "VecEnv",
    "__version__",
    "MAX_THREADS",
    "evaluate",
    "episode_ids",
    "pixel_oracle_replies",
    "summarize",
    "DecisionVecEnv",
    "GearAnchorSet",
    "gear_advantages",
    "read_png",
    "_after_fork_in_child",
    "_fork_generation",
    "bench_planners",
]

__version__: str
#: Most worker threads a pool takes (``num_threads``, ``--threads``); more is a ``ConfigError``.
MAX_THREADS: int

class GvlnError(Exception):
    """Root of every error raised by gvln."""

class ConfigError(GvlnError, ValueError):
    """A configuration value is invalid (unknown preset, split, out-of-range field)."""

class ShapeError(GvlnError, ValueError):
    """An array has the wrong shape, dtype or length."""

class InvalidInputError(GvlnError, ValueError):
    """An input is malformed, out of range, or a call came in the wrong order."""

class SimulationError(GvlnError):
    """The simulator failed."""

class GvlnIOError(GvlnError, OSError):
    """Reading or writing a file failed."""

class PanicError(GvlnError):
    """A Rust panic was caught (a bug in gvln)."""

@final
class VecEnv:
    """``num_envs`` Rust environments of ``kind`` ("nav" or "point_nav") stepped in parallel."""

    def __new__(
        cls,
        kind: str,
        num_envs: int = 1,
        num_threads: int = 0,
        env_id_offset: int = 0,
        config_json: str = "{}",
    ) -> VecEnv: ...
    def reset(self, reset_mask: Any = None, seeds: list[int] | None = None) -> tuple[bool, bool]: ...
    def step(self, actions: Any) -> tuple[bool, bool]: ...
    def views(self) -> dict[str, np.ndarray]: ...
    def episode_info(self, i: int) -> dict[str, Any]: ...
    def episode_metrics(self, i: int) -> dict[str, Any] | None: ...
    def ground_truth_actions(self, i: int) -> list[int]: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def kind(self) -> str: ...
    @property
    def config_json(self) -> str: ...
    @property
    def image_shape(self) -> tuple[int, int]: ...
    @property
    def has_rgb(self) -> bool: ...
    @property
    def num_tokens(self) -> int: ...
    @property
    def goal_size(self) -> int: ...
    @property
    def max_depth_m(self) -> float: ...
    @property
    def vocabulary(self) -> list[str] | None: ...
    @property
    def max_episode_steps(self) -> int: ...

def evaluate(
    policy: Callable[[dict[str, Any]], Any] | dict[str, Any] | None = None,
    *,
    split: str = "val_unseen",
    episodes: int = 100,
    seed: int = 0,
    task: str = "r2r_ce",
    style: str = "r2r",
    rig: str = "groundingvln",
    depth_noise: str = "none",
    num_threads: int = 0,
    policy_name: str = "shortest-path",
    policy_kind: str = "primitive",
    pose: str = "gt",
    episode_ids: list[str] | None = None,
    return_episodes: bool = False,
    on_episode: Callable[[dict[str, Any]], Any] | None = None,
    with_messages: bool = True,
    ndtw: str = "exact",
) -> Any: ...
def summarize(records: list[dict[str, Any]], *, policy: str = "python", seconds: float = 0.0) -> dict[str, Any]: ...
def episode_ids(
    *, split: str = "val_unseen", episodes: int = 100, seed: int = 0, task: str = "r2r_ce", style: str = "r2r"
) -> list[str]: ...
def pixel_oracle_replies(
    *,
    split: str = "val_unseen",
    episodes: int = 100,
    seed: int = 0,
    task: str = "r2r_ce",
    style: str = "r2r",
    rig: str = "groundingvln",
    depth_noise: str = "none",
    pose: str = "gt",
    episode_ids: list[str] | None = None,
    num_threads: int = 0,
) -> dict[str, list[str]]: ...

@final
class DecisionVecEnv:
    """``num_envs`` high-level Rust environments of ``kind`` ("pixel_goal" or "grounded")."""

    def __new__(
        cls,
        kind: str,
        num_envs: int = 1,
        num_threads: int = 0,
        env_id_offset: int = 0,
        config_json: str = "{}",
    ) -> DecisionVecEnv: ...
    def reset(self, reset_mask: Any = None, seeds: list[int] | None = None) -> None: ...
    def step_pixel(self, kind: Any, direction: Any, point: Any) -> None: ...
    def step_text(self, texts: Any) -> None: ...
    def views(self) -> dict[str, np.ndarray]: ...
    def episode_info(self, i: int) -> dict[str, Any]: ...
    def episode_metrics(self, i: int) -> dict[str, Any] | None: ...
    def decision_info(self, i: int) -> dict[str, Any]: ...
    def gear_info(self, i: int) -> dict[str, Any] | None: ...
    def gold_text(self, i: int) -> str: ...
    def prompt_json(self, i: int) -> str: ...
    def reference_path(self, i: int) -> list[list[float]]: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def kind(self) -> str: ...
    @property
    def config_json(self) -> str: ...
    @property
    def image_shape(self) -> tuple[int, int]: ...
    @property
    def num_tokens(self) -> int: ...
    @property
    def max_depth_m(self) -> float: ...
    @property
    def vocabulary(self) -> list[str]: ...
    @property
    def max_episode_steps(self) -> int: ...

@final
class GearAnchorSet:
    """GEAR anchors (live closed-loop states or a GEAR set on disk) scored in Rust."""

    @staticmethod
    def from_live(
        config_json: str = "{}", count: int = 8, num_envs: int = 2, seed: int = 0, num_threads: int = 0
    ) -> GearAnchorSet: ...
    @staticmethod
    def open(path: str, gear_config_json: str = "{}", num_threads: int = 0) -> GearAnchorSet: ...
    def save(self, path: str) -> int: ...
    def __len__(self) -> int: ...
    @property
    def ids(self) -> list[str]: ...
    def index(self, anchor: int | str) -> int: ...
    def score(self, anchor: int | str, text: str) -> dict[str, Any]: ...
    def rewards(self, anchors: Any, texts: list[str]) -> np.ndarray: ...
    def score_groups(
        self, anchors: Any, completions: Any
    ) -> tuple[np.ndarray, list[list[dict[str, Any]]], np.ndarray]: ...
    def prompt_json(self, anchor: int | str) -> str: ...
    def image(self, anchor: int | str) -> np.ndarray: ...
    def context_images(self, anchor: int | str) -> np.ndarray: ...
    def gold_text(self, anchor: int | str) -> str | None: ...
    def anchor_info(self, anchor: int | str) -> dict[str, Any]: ...
    @property
    def gear_config_json(self) -> str: ...

def gear_advantages(
    rewards: np.ndarray,
    valid: list[bool],
    correct: list[bool],
    group_size: int,
    *,
    eps_a: float = 0.05,
    tau_var: float = 0.02,
    w_wrong: float = 0.40,
) -> np.ndarray: ...
def read_png(path: str | os.PathLike[str]) -> np.ndarray: ...
def _after_fork_in_child() -> None: ...
def _fork_generation() -> int: ...
def bench_planners(
    planners: dict[str, str | Callable[..., Any]],
    *,
    houses: int = 2,
    pairs: int = 3,
    seed: int = 0,
    split: str = "val_unseen",
    task: str = "r2r_ce",
    rig: str = "groundingvln",
    depth_noise: str = "none",
    pose: str = "gt",
    max_steps: int = 500,
    num_threads: int = 0,
) -> str: ...
