"""Type stubs of the native module ``gvln._core`` (checked by ``python -m mypy.stubtest gvln._core``)."""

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
    "evaluate",
    "episode_ids",
    "pixel_oracle_replies",
    "summarize",
]

__version__: str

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
    def reset(self, reset_mask: Any = None, seeds: list[int] | None = None) -> None: ...
    def step(self, actions: Any) -> None: ...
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
