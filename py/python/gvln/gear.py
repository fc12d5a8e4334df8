"""GEAR rewards for GRPO trainers, scored in Rust.

- :class:`RewardFunction`: a TRL ``GRPOTrainer`` reward function over a GEAR set (the data
  engine's export, ``docs/gear_set.md``) or a :class:`gvln._core.GearAnchorSet`;
- :func:`compute_score`: verl's custom reward signature;
- :func:`advantages`: the group-relative advantages (ε_A 0.05, τ_var 0.02, w_wrong 0.40);
- :class:`GearAnchors`: G completions per anchor for N anchors at a time (what
  ``gvln/GearAnchors-v0`` wraps), anchors from a GEAR set or from live closed-loop states.
"""

from __future__ import annotations

import base64
import copy
import json
import os
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gvln import _core

__all__ = ["GearAnchors", "RewardFunction", "advantages", "completion_text", "compute_score", "open_set"]

_SETS: dict[str, _core.GearAnchorSet] = {}
_SETS_LOCK = threading.Lock()


def open_set(gear_set_dir: str | os.PathLike[str], *, num_threads: int = 0) -> _core.GearAnchorSet:
    """The anchors of the GEAR set at ``gear_set_dir`` (a directory with ``manifest.json``, or a
    data-engine export whose ``gear/`` holds one), loaded once per process and path."""
    key = str(Path(gear_set_dir).resolve())
    with _SETS_LOCK:
        s = _SETS.get(key)
        if s is None:
            s = _core.GearAnchorSet.open(key, "{}", num_threads)
            _SETS[key] = s
        return s


def completion_text(completion: Any) -> str:
    """The model text of one TRL completion: a str (standard format), or a conversational list of
    message dicts whose last assistant message's ``content`` is a str or a list of parts with
    ``{"type": "text", "text": ...}``."""
    if isinstance(completion, str):
        return completion
    if isinstance(completion, dict):
        completion = [completion]
    if isinstance(completion, Sequence):
        msgs = [m for m in completion if isinstance(m, dict)]
        assistant = [m for m in msgs if m.get("role", "assistant") == "assistant"]
        if assistant:
            content = assistant[-1].get("content", "")
            if isinstance(content, str):
                return content
            if isinstance(content, Sequence):
                return "".join(
                    str(p.get("text", "")) for p in content if isinstance(p, dict) and p.get("type", "text") == "text"
                )
    raise _core.InvalidInputError(
        f"a completion is a str or a list of chat message dicts, got {type(completion).__name__}"
    )


class RewardFunction:
    """GEAR's reward as a TRL ``GRPOTrainer`` reward function.

    ``RewardFunction("out/export")`` (or a ``gear/`` set directory, or ``anchors=`` a
    :class:`gvln._core.GearAnchorSet`) is called as TRL calls reward functions:
    ``reward(prompts=..., completions=..., completion_ids=..., anchor_id=[...], **other_columns)``,
    where ``anchor_id`` (the dataset column named by ``anchor_column``) holds one anchor id (or
    index) per completion; completions are str or conversational message lists. It returns one
    float per completion, R_t of the GEAR reward (−1 for a malformed output). When TRL passes
    ``log_extra``, the invalid flag and the decision-correct flag are logged per completion.
    """

    def __init__(
        self,
        gear_set_dir: str | os.PathLike[str] | None = None,
        *,
        anchors: _core.GearAnchorSet | None = None,
        anchor_column: str = "anchor_id",
        num_threads: int = 0,
        log_breakdown: bool = False,
    ) -> None:
        if (gear_set_dir is None) == (anchors is None):
            raise _core.ConfigError("give exactly one of gear_set_dir and anchors")
        self.set = anchors if anchors is not None else open_set(gear_set_dir, num_threads=num_threads)  # type: ignore[arg-type]
        self.anchor_column = anchor_column
        self.log_breakdown = log_breakdown
        self.__name__ = "gear_reward"

    def __call__(self, prompts: Any = None, completions: Sequence[Any] | None = None, **kwargs: Any) -> list[float]:
        if completions is None:
            raise _core.InvalidInputError("the reward function needs completions")
        if self.anchor_column not in kwargs:
            raise _core.InvalidInputError(
                f"no dataset column {self.anchor_column!r} among the reward kwargs {sorted(kwargs)}; "
                "the GEAR prompt dataset has one anchor id per row"
            )
        ids = list(kwargs[self.anchor_column])
        texts = [completion_text(c) for c in completions]
        if len(ids) != len(texts):
            raise _core.ShapeError(f"{len(texts)} completions but {len(ids)} {self.anchor_column} values")
        log_extra = kwargs.get("log_extra")
        if self.log_breakdown or callable(log_extra):
            scores = [self.set.score(a, t) for a, t in zip(ids, texts, strict=True)]
            if callable(log_extra):
                log_extra("gear_invalid", [float(s["invalid"]) for s in scores])
                log_extra("gear_decision_correct", [float(s["decision_correct"]) for s in scores])
            return [float(s["total"]) for s in scores]
        return [float(r) for r in self.set.rewards(ids, texts)]


def _pick(d: Any, *keys: str) -> Any:
    if isinstance(d, dict):
        for k in keys:
            if d.get(k) is not None:
                return d[k]
    return None


def compute_score(
    data_source: str, solution_str: str, ground_truth: Any, extra_info: dict[str, Any] | None = None
) -> dict[str, Any]:
    """verl's custom reward (``custom_reward_function.name = compute_score``).

    The anchor id comes from ``extra_info["anchor_id"]`` or ``ground_truth["anchor_id"]`` (or a str
    ``ground_truth``); the set from ``extra_info["gear_set_dir"]`` / ``ground_truth["gear_set_dir"]``,
    else ``extra_info["gear_set"]`` (the export writes ``"gear"``, relative) resolved against
    ``$GVLN_GEAR_ROOT`` (or the working directory). Returns ``{"score": R_t, ...}`` with the
    numeric reward terms alongside (verl logs them as ``reward_extra_info``)."""
    # `is None`, not `or`: anchor index 0 is an anchor
    anchor = _pick(extra_info, "anchor_id")
    if anchor is None:
        anchor = _pick(ground_truth, "anchor_id")
    if anchor is None and isinstance(ground_truth, str):
        anchor = ground_truth
    if anchor is None:
        raise _core.InvalidInputError(
            f"{data_source}: no anchor id in extra_info['anchor_id'] or ground_truth['anchor_id']"
        )
    set_dir = _pick(extra_info, "gear_set_dir") or _pick(ground_truth, "gear_set_dir")
    if set_dir is None:
        rel = _pick(extra_info, "gear_set")
        if rel is None:
            raise _core.ConfigError(
                f"{data_source}: no GEAR set: give extra_info['gear_set_dir'] (or 'gear_set' with $GVLN_GEAR_ROOT)"
            )
        set_dir = Path(os.environ.get("GVLN_GEAR_ROOT", ".")) / str(rel)
    s = open_set(set_dir).score(anchor, solution_str)
    out: dict[str, Any] = {"score": float(s["total"])}
    for k, v in s.items():
        if isinstance(v, bool):
            out[k] = float(v)
        elif isinstance(v, int | float) and k != "total":
            out[k] = float(v)
    return out


def advantages(
    rewards: Any,
    groups: int,
    *,
    valid: Any = None,
    correct: Any = None,
    eps_a: float = 0.05,
    tau_var: float = 0.02,
    w_wrong: float = 0.40,
) -> np.ndarray:
    """GEAR's group-relative advantages ``A_i = w (r_i - mean) / max(std, eps_a)`` over ``rewards``
    split into consecutive groups of ``groups`` (the group size G; population std). ``w`` is 0 when
    every output of a group is invalid or std < ``tau_var``, ``w_wrong`` when no decision of the
    group is correct, else 1; ``valid`` / ``correct`` default to all True. A 2-D ``[N, G]`` input
    keeps its shape."""
    if isinstance(groups, bool) or not isinstance(groups, int | np.integer) or groups < 2:
        raise _core.ConfigError(f"group_size = {groups!r} must be an int >= 2 (a group needs a spread)")
    r = np.asarray(rewards, dtype=np.float64)
    shape = r.shape
    if r.ndim == 2 and r.shape[1] != groups:
        raise _core.ShapeError(f"rewards of shape {r.shape} are [N, G] groups of {r.shape[1]}, but groups = {groups}")
    if r.ndim > 2:
        raise _core.ShapeError(f"rewards must be 1-D or [N, G], found shape {r.shape}")
    flat = np.ascontiguousarray(r.reshape(-1))
    n = flat.size
    v = [True] * n if valid is None else [bool(x) for x in np.asarray(valid).reshape(-1)]
    c = [True] * n if correct is None else [bool(x) for x in np.asarray(correct).reshape(-1)]
    a = _core.gear_advantages(flat, v, c, int(groups), eps_a=eps_a, tau_var=tau_var, w_wrong=w_wrong)
    return np.asarray(a).reshape(shape)


def _with_image_urls(messages: list[dict[str, Any]], files: list[Path], anchor_id: str) -> list[dict[str, Any]]:
    """``messages`` with their ``{"type": "image"}`` parts, in order, replaced by PNG data URLs of
    ``files`` (the export's own PNGs: no re-encoding); the counts must agree."""
    lists = [m["content"] for m in messages if isinstance(m.get("content"), list)]
    parts = [c for content in lists for c in content if c.get("type") == "image"]
    if len(parts) != len(files):
        raise _core.InvalidInputError(
            f"anchor {anchor_id!r}: its prompt has {len(parts)} image parts but its row lists {len(files)} images"
        )
    for part, f in zip(parts, files, strict=True):
        url = "data:image/png;base64," + base64.b64encode(f.read_bytes()).decode("ascii")
        part.clear()
        part.update({"type": "image_url", "image_url": {"url": url}})
    return messages


class GearAnchors:
    """N anchors at a time, G completions each: the sampling loop of a GEAR trainer.

    Anchors come from exactly one of ``gear_set_dir`` (a GEAR set / data-engine export),
    ``anchors`` (a :class:`gvln._core.GearAnchorSet`) or ``live_anchors=K`` (K anchors at live
    closed-loop states: grounded envs following the pixel oracle from ``seed``, keeping the states
    GEAR retains, i.e. a target-bearing gold cell valid with Q ≥ 0.80 as in the paper; keyword
    arguments are their config, as for ``gvln/Grounded-v0``). Sub-env ``i`` holds anchor ``order[cursor + i]``
    (cycling); ``reset(seed)`` shuffles the order with ``seed`` (None: file order) and returns the
    prompts; ``step(completions)`` scores them, advances the cursor by N and returns
    ``(rewards [N, G], breakdowns (N lists of G dicts), advantages [N, G])``.

    A prompt is ``{"anchor_id", "anchor_index", "messages", "images"}``: ``messages`` the OpenAI
    chat messages (image parts as PNG data URLs when ``image_urls``, else ``{"type": "image"}``
    placeholders), ``images`` the stitched RGB arrays (uint8 HxWx3) in the messages' order: up to 3
    context images of earlier decision steps, then the current view. GEAR-set anchors
    carry their prompt in the export's ``gear_prompts.jsonl`` (read when present), else only the
    image. Each call returns fresh ``messages`` (append the model's reply freely); the image arrays
    are shared between calls and read-only.
    """

    def __init__(
        self,
        num_envs: int = 1,
        *,
        gear_set_dir: str | os.PathLike[str] | None = None,
        anchors: _core.GearAnchorSet | None = None,
        live_anchors: int | None = None,
        seed: int = 0,
        num_threads: int = 0,
        image_urls: bool = False,
        **config: Any,
    ) -> None:
        given = [x is not None for x in (gear_set_dir, anchors, live_anchors)]
        if sum(given) != 1:
            raise _core.ConfigError("give exactly one of gear_set_dir, anchors and live_anchors")
        if config and live_anchors is None:
            # a set on disk or in memory is already built: these would be silently ignored
            raise _core.ConfigError(
                f"keyword arguments {sorted(config)} configure the envs of live_anchors; "
                "with gear_set_dir or anchors they have nothing to configure"
            )
        if num_envs < 1:
            raise _core.ConfigError(f"num_envs must be >= 1, found {num_envs}")
        from gvln.envs import decision_config_json

        self.num_envs = int(num_envs)
        self._prompt_rows: dict[str, dict[str, Any]] = {}
        self._prompt_root: Path | None = None
        if gear_set_dir is not None:
            self.set = open_set(gear_set_dir, num_threads=num_threads)
            self._load_prompt_rows(Path(gear_set_dir))
        elif anchors is not None:
            self.set = anchors
        else:
            self.set = _core.GearAnchorSet.from_live(
                decision_config_json("grounded", config),
                int(live_anchors or 0),
                min(self.num_envs, 8),
                seed,
                num_threads,
            )
        self.image_urls = image_urls
        self.ids: list[str] = self.set.ids
        self._order = np.arange(len(self.ids))
        self._cursor = 0
        self._prompts: dict[int, dict[str, Any]] = {}
        first = self.set.image(0)
        self.image_shape: tuple[int, int] = (int(first.shape[0]), int(first.shape[1]))

    def _load_prompt_rows(self, d: Path) -> None:
        for p in (d / "gear_prompts.jsonl", d.parent / "gear_prompts.jsonl"):
            if p.exists():
                with open(p) as f:
                    for line in f:
                        row = json.loads(line)
                        self._prompt_rows[str(row["anchor_id"])] = row
                self._prompt_root = p.parent
                return

    def indices(self) -> list[int]:
        """The anchor index each sub-env holds now."""
        m = len(self._order)
        return [int(self._order[(self._cursor + i) % m]) for i in range(self.num_envs)]

    def _prompt(self, i: int) -> dict[str, Any]:
        p = self._prompts.get(i)
        if p is None:
            p = self._build_prompt(i)
            for im in p["images"]:
                im.flags.writeable = False
            self._prompts[i] = p
        # the cache must not see a caller's edits (a trainer appends its reply to the messages)
        return {**p, "messages": copy.deepcopy(p["messages"]), "images": list(p["images"])}

    def _build_prompt(self, i: int) -> dict[str, Any]:
        aid = self.ids[i]
        image = self.set.image(i)
        row = self._prompt_rows.get(aid)
        files = row.get("images") if row is not None else None
        if files and self._prompt_root is not None:
            # the dataset's own current image (the visual-memory rendering, landmarks marked), not
            # the raw frame in rgb.npy: the policy sees what the SFT and RL rows show
            image = _core.read_png(str(self._prompt_root / files[-1]))
        if row is not None:
            messages = copy.deepcopy(row.get("prompt", []))
            if self.image_urls and files and self._prompt_root is not None:
                messages = _with_image_urls(messages, [self._prompt_root / f for f in files], aid)
        else:
            try:
                messages = json.loads(self.set.prompt_json(i))
            except _core.InvalidInputError:
                messages = [{"role": "user", "content": [{"type": "image"}]}]
        if not self.image_urls:
            for m in messages:
                content = m.get("content")
                if isinstance(content, list):
                    m["content"] = [{"type": "image"} if c.get("type") == "image_url" else c for c in content]
        images = [*self.set.context_images(i), image]
        return {"anchor_id": aid, "anchor_index": i, "messages": messages, "images": images}

    def prompts(self) -> list[dict[str, Any]]:
        """The prompts of the anchors the sub-envs hold now."""
        return [self._prompt(i) for i in self.indices()]

    def reset(self, seed: int | None = None) -> list[dict[str, Any]]:
        """Restart the anchor order (shuffled with ``seed``, file order when None)."""
        m = len(self.ids)
        self._order = np.arange(m) if seed is None else np.random.default_rng(seed).permutation(m)
        self._cursor = 0
        return self.prompts()

    def step(self, completions: Sequence[Sequence[str]]) -> tuple[np.ndarray, list[list[dict[str, Any]]], np.ndarray]:
        """Score ``completions[i]`` (G str) at sub-env ``i``'s anchor; then move to the next anchors."""
        if len(completions) != self.num_envs:
            raise _core.ShapeError(f"completions has {len(completions)} groups, expected num_envs = {self.num_envs}")
        for i, g in enumerate(completions):
            # a str is a sequence too: its characters are not G completions
            if isinstance(g, (str, bytes)) or not isinstance(g, Sequence):
                raise _core.ShapeError(
                    f"completions[{i}] is a {type(g).__name__}; each sub-env takes a list of its G completions"
                )
        groups = [[completion_text(c) for c in g] for g in completions]
        rewards, breakdowns, adv = self.set.score_groups(self.indices(), groups)
        self._cursor = (self._cursor + self.num_envs) % len(self._order)
        return rewards, breakdowns, adv
