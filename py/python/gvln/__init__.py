"""gvln: grounded vision-and-language navigation in continuous environments, simulated in Rust.

``import gvln`` registers ``gvln/Nav-v0``, ``gvln/PointNav-v0``, ``gvln/PixelGoal-v0`` and
``gvln/Grounded-v0`` with gymnasium (single-env ``entry_point`` and native ``vector_entry_point``)
and ``gvln/GearAnchors-v0`` (``vector_entry_point`` only: ``gymnasium.make_vec``). Errors of the
envs and the native core derive from :class:`GvlnError`; ``gvln.torch`` raises plain
``ValueError``/``TypeError`` for bad tensors.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium

from gvln import _core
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
from gvln.envs import (
    ACTIONS,
    GroundedEnv,
    GroundedVectorEnv,
    GvlnVectorEnv,
    NavEnv,
    NavVectorEnv,
    PixelGoalEnv,
    PixelGoalVectorEnv,
    PointNavEnv,
    PointNavVectorEnv,
    _num_threads,
    _u64,
)

__all__ = [
    "ACTIONS",
    "ConfigError",
    "GvlnError",
    "GvlnIOError",
    "GroundedEnv",
    "GroundedVectorEnv",
    "GvlnVectorEnv",
    "InvalidInputError",
    "NavEnv",
    "NavVectorEnv",
    "PanicError",
    "PixelGoalEnv",
    "PixelGoalVectorEnv",
    "PointNavEnv",
    "PointNavVectorEnv",
    "ShapeError",
    "SimulationError",
    "VecEnv",
    "__version__",
    "evaluate",
]


#: The keyword arguments of :func:`evaluate` (those of the core's ``evaluate`` but ``policy_name``,
#: which the string form of ``policy`` sets).
_EVALUATE_KWARGS = frozenset(
    {
        "split",
        "episodes",
        "seed",
        "task",
        "style",
        "rig",
        "depth_noise",
        "num_threads",
        "policy_kind",
        "pose",
        "episode_ids",
        "return_episodes",
        "on_episode",
        "with_messages",
        "ndtw",
    }
)


def evaluate(policy: Any = "shortest-path", **kwargs: Any) -> Any:
    """Evaluate ``policy`` closed-loop and return the summary dict of ``gvln eval --json`` (same keys
    as ``Summary::to_json``; decision policies add ``invalid_decisions`` and ``grounding``).

    ``policy`` is one of:

    - a built-in name: ``"shortest-path"``, ``"random"``, ``"forward"`` (primitive actions) or
      ``"pixel-oracle"`` (the gold grounded decisions as protocol text);
    - ``{"http": {"base_url": "http://host:port", "model": NAME}}`` (optional ``timeout_s``,
      ``retries``, ``temperature``, ``max_tokens``, ``seed``): an OpenAI-compatible VLM server,
      exactly ``gvln eval --policy http``;
    - a callable. With ``policy_kind="primitive"`` (the default) it takes the step observation dict
      (``rgb`` HxWx3 uint8, ``depth`` HxWx1 float32, ``instruction``, ``episode_id``, ``step``) and
      returns an action int (0 STOP, 1 FORWARD, 2 LEFT, 3 RIGHT). With ``policy_kind="decision"`` it
      takes the decision dict (``messages``: the OpenAI chat messages ``gvln eval --policy http``
      would send, images as PNG data URLs, or ``None`` with ``with_messages=False``; ``rgb`` the
      stitched HxWx3 uint8 view; ``instruction``; ``subtasks``; ``history`` (previous ``<think>``
      texts); ``episode_id``; ``decision_index``; ``step``) and returns the model's text (parsed by
      the protocol; malformed text is an invalid decision, counted in ``invalid_decisions``) or a
      structured dict ``{"kind": "MOVE", "point": [x, y]}`` / ``{"kind": "TURN", "direction":
      "left"}`` / ``{"kind": "STOP"}`` (normalized [0, 1000] points; optional ``label``,
      ``subtask``, ``think``).

    Callables run on the evaluator's threads with the GIL held only for the call (use
    ``num_threads=1`` for a policy that is not thread-safe); an exception they raise ends the
    evaluation and is re-raised as it was.

    Keyword arguments: ``split`` ("val_unseen"), ``episodes`` (100, generated from ``seed``),
    ``seed`` (0), ``task`` ("r2r_ce"), ``style`` ("r2r"), ``rig`` ("groundingvln"), ``depth_noise``
    ("none"), ``pose`` ("gt"), ``num_threads`` (0 = all), ``episode_ids`` (evaluate only these ids
    of the generated set: a shard), ``on_episode`` (called with each episode record dict as its
    house finishes), ``return_episodes`` (return ``(summary, records)``, records in set order),
    ``ndtw`` ("exact", the original definition, or "fastdtw", VLN-CE's default, as ``gvln eval
    --fastdtw``).
    """
    unknown = sorted(set(kwargs) - _EVALUATE_KWARGS)
    if unknown:
        raise _core.ConfigError(
            f"evaluate() got unknown keyword argument(s) {', '.join(unknown)}; "
            f"valid: {', '.join(sorted(_EVALUATE_KWARGS))}"
        )
    # the core takes these as unsigned ints: a negative one would be a bare OverflowError
    for key in ("episodes", "seed"):
        if key in kwargs:
            _u64(kwargs[key], key)
    if kwargs.get("on_episode") is not None and not callable(kwargs["on_episode"]):
        raise _core.ConfigError(f"on_episode must be callable, found {kwargs['on_episode']!r}")
    if "num_threads" in kwargs:
        kwargs["num_threads"] = _num_threads(kwargs["num_threads"])
    if isinstance(policy, str):
        return _evaluate(None, policy_name=policy, **kwargs)
    return _evaluate(policy, **kwargs)


def _register() -> None:
    for name, single, vector in (
        ("gvln/Nav-v0", "gvln.envs:NavEnv", "gvln.envs:NavVectorEnv"),
        ("gvln/PointNav-v0", "gvln.envs:PointNavEnv", "gvln.envs:PointNavVectorEnv"),
        ("gvln/PixelGoal-v0", "gvln.envs:PixelGoalEnv", "gvln.envs:PixelGoalVectorEnv"),
        ("gvln/Grounded-v0", "gvln.envs:GroundedEnv", "gvln.envs:GroundedVectorEnv"),
    ):
        if name not in gymnasium.registry:
            gymnasium.register(id=name, entry_point=single, vector_entry_point=vector)
    if "gvln/GearAnchors-v0" not in gymnasium.registry:
        gymnasium.register(id="gvln/GearAnchors-v0", vector_entry_point="gvln.envs:GearAnchorsVectorEnv")


_register()
# rayon pools do not survive fork(): a forked child rebuilds the pool of every batch it inherited.
os.register_at_fork(after_in_child=_core._after_fork_in_child)
