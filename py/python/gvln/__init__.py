"""gvln: grounded vision-and-language navigation in continuous environments, simulated in Rust.

``import gvln`` registers ``gvln/Nav-v0`` and ``gvln/PointNav-v0`` with gymnasium (single-env
``entry_point`` and native ``vector_entry_point``). Errors derive from :class:`GvlnError`.
"""

from __future__ import annotations

from typing import Any

import gymnasium

from gvln._core import (
    ConfigError,
    GvlnError,
    GvlnIOError,
    InvalidInputError,
    PanicError,
    ShapeError,
    SimulationError,
    VecEnv,
    __version__,
)
from gvln._core import evaluate as _evaluate
from gvln.envs import ACTIONS, GvlnVectorEnv, NavEnv, NavVectorEnv, PointNavEnv, PointNavVectorEnv

__all__ = [
    "ACTIONS",
    "ConfigError",
    "GvlnError",
    "GvlnIOError",
    "GvlnVectorEnv",
    "InvalidInputError",
    "NavEnv",
    "NavVectorEnv",
    "PanicError",
    "PointNavEnv",
    "PointNavVectorEnv",
    "ShapeError",
    "SimulationError",
    "VecEnv",
    "__version__",
    "evaluate",
]


def evaluate(policy: Any = "shortest-path", **kwargs: Any) -> dict[str, Any]:
    """Evaluate ``policy`` closed-loop and return the summary dict of ``gvln eval --json``.

    ``policy`` is a built-in name (``"shortest-path"``, ``"random"``, ``"forward"``) or a callable
    taking the step observation dict (``rgb`` HxWx3 uint8, ``depth`` HxWx1 float32, ``instruction``
    str, ``episode_id`` str, ``step`` int) and returning an action int (0 STOP, 1 FORWARD, 2 LEFT,
    3 RIGHT); it runs in the evaluator's threads with the GIL held only for the call. Keyword
    arguments: ``split`` ("val_unseen"), ``episodes`` (100), ``seed`` (0), ``task`` ("r2r_ce"),
    ``style`` ("r2r"), ``rig`` ("groundingvln"), ``depth_noise`` ("none"), ``num_threads`` (0 = all).
    """
    if isinstance(policy, str):
        return _evaluate(None, policy_name=policy, **kwargs)
    return _evaluate(policy, **kwargs)


def _register() -> None:
    for name, single, vector in (
        ("gvln/Nav-v0", "gvln.envs:NavEnv", "gvln.envs:NavVectorEnv"),
        ("gvln/PointNav-v0", "gvln.envs:PointNavEnv", "gvln.envs:PointNavVectorEnv"),
    ):
        if name not in gymnasium.registry:
            gymnasium.register(id=name, entry_point=single, vector_entry_point=vector)


_register()
