"""Training objectives of the paper for users with their own torch loop (``pip install gvln[torch]``).

- :func:`coordinate_sft_loss`: the coordinate-aware SFT objective (appendix "Coordinate-Aware
  Supervised Fine-Tuning"): token-weighted cross-entropy plus
  ``lambda_coord * mean_c SmoothL1_delta(c_hat / s_coord, c / s_coord)``, where at each coordinate
  digit position ``k`` the logits are restricted to the ten digit tokens, the expected digit is
  ``d_hat_k = sum_d d * p_k(d)`` and the coordinate is rebuilt from its place values,
  ``c_hat = sum_k v_k * d_hat_k``.
- :func:`gear_policy_loss`: the GEAR objective (appendix "Group-Relative Optimization Details"):
  the token-level clipped importance ratio with the group-relative advantages, averaged per output
  over its tokens and then over outputs, plus ``beta`` times the sampled-token KL proxy
  ``exp(Delta) - Delta - 1``, ``Delta = log pi_SFT - log pi_theta``, averaged over tokens.

The paper gives GEAR's ``epsilon = 0.20`` and ``beta = 0.02`` (the defaults here) but no values for
``lambda_coord``, ``delta`` and ``s_coord``, nor the token weights of ``L_wCE``: those are required
arguments (uniform weights unless given).

Alignment: ``logits`` are a causal LM's outputs over the same sequence as ``labels`` (Hugging Face
convention), so with ``shift=True`` the logits at position ``t - 1`` predict ``labels[:, t]``;
positions always index ``labels``. ``ignore_index`` (-100) marks label tokens without loss.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

try:
    import torch
    import torch.nn.functional as F
except ImportError as e:  # pragma: no cover - exercised only without torch
    raise ImportError(
        "gvln.torch needs PyTorch: install it with `pip install gvln[torch]` (or `pip install torch`)"
    ) from e

if TYPE_CHECKING:
    from torch import Tensor

__all__ = [
    "GEAR_BETA",
    "GEAR_CLIP_EPS",
    "Coordinate",
    "CoordinateSFTLoss",
    "GearLoss",
    "bracket_token_ids",
    "coordinate_sft_loss",
    "digit_token_ids",
    "expected_coordinates",
    "find_coordinates",
    "gear_policy_loss",
    "sampled_token_kl",
    "space_token_ids",
    "token_logprobs",
]

#: Policy-ratio clipping range epsilon (paper, Table "GEAR optimization hyperparameters").
GEAR_CLIP_EPS = 0.20
#: Sampled-token KL coefficient beta (same table).
GEAR_BETA = 0.02


@dataclass(frozen=True)
class Coordinate:
    """One coordinate value in the labels: its row, the label positions of its digits (most
    significant first) and its integer value."""

    batch: int
    positions: tuple[int, ...]
    value: int


class CoordinateSFTLoss(NamedTuple):
    """``total = wce + lambda_coord * coord``; ``coord`` is 0 when there are no coordinates."""

    total: Tensor
    wce: Tensor
    coord: Tensor
    num_coordinates: int


class GearLoss(NamedTuple):
    """``total = policy + beta * kl``; ``clip_fraction`` is the share of valid tokens whose ratio
    left ``[1 - eps, 1 + eps]`` (a diagnostic, no gradient)."""

    total: Tensor
    policy: Tensor
    kl: Tensor
    clip_fraction: Tensor


def _vocab(tokenizer: Any) -> dict[str, int]:
    get_vocab = getattr(tokenizer, "get_vocab", None)
    if get_vocab is None:
        raise TypeError(f"tokenizer {type(tokenizer).__name__} has no get_vocab(); pass token ids directly")
    vocab: dict[str, int] = get_vocab()
    return vocab


def _token_text(tokenizer: Any, token_id: int) -> str:
    text: str = tokenizer.decode([token_id])
    return text


def digit_token_ids(tokenizer: Any) -> list[int]:
    """The ids of the single tokens ``'0'`` .. ``'9'`` (in digit order) of a Hugging Face style
    tokenizer (``get_vocab()``, ``decode``). Errors when a digit is not one token: the objective
    needs one digit per position."""
    vocab = _vocab(tokenizer)
    ids = []
    for d in "0123456789":
        if d not in vocab:
            raise ValueError(f"digit {d!r} is not a single token of {type(tokenizer).__name__}")
        ids.append(vocab[d])
    return ids


def bracket_token_ids(tokenizer: Any) -> tuple[list[int], list[int], list[int]]:
    """Token ids that can open (text ends with ``[``), separate (text is ``,`` with optional spaces)
    and close (text starts with ``]``) a ``[x,y]`` point, for :func:`find_coordinates`. Scans the
    whole vocabulary once (merged tokens such as ``|[`` or ``]</`` are included)."""
    opens, seps, closes = [], [], []
    for token_id in sorted(set(_vocab(tokenizer).values())):
        text = _token_text(tokenizer, token_id)
        if text.endswith("["):
            opens.append(token_id)
        if text.strip() == ",":
            seps.append(token_id)
        if text.startswith("]"):
            closes.append(token_id)
    return opens, seps, closes


def space_token_ids(tokenizer: Any) -> list[int]:
    """Token ids whose text is whitespace only (Qwen-style pre-tokenisation splits ``", "`` into
    ``","`` and ``" "``), for the ``space_ids`` of :func:`find_coordinates`."""
    out = []
    for token_id in sorted(set(_vocab(tokenizer).values())):
        text = _token_text(tokenizer, token_id)
        if text and not text.strip():
            out.append(token_id)
    return out


def _check_digit_ids(digit_ids: Sequence[int]) -> list[int]:
    ids = [int(i) for i in digit_ids]
    if len(ids) != 10 or len(set(ids)) != 10:
        raise ValueError(f"digit_token_ids must be 10 distinct ids for '0'..'9', got {ids}")
    return ids


def find_coordinates(
    labels: Tensor,
    digit_token_ids: Sequence[int],
    open_ids: Iterable[int],
    sep_ids: Iterable[int],
    close_ids: Iterable[int],
    space_ids: Iterable[int] = (),
) -> list[Coordinate]:
    """Every ``[x,y]`` point in ``labels`` [B, T]: an open token, digits, a separator, digits, a close
    token, each digit one token, with whitespace-only tokens (``space_ids``, see
    :func:`space_token_ids`) allowed around the separator and inside the brackets (the action JSON's
    ``[905, 961]``). Returns two :class:`Coordinate` per point (x then y), in order. Runs of digits
    outside such a span (counts, distances) are not coordinates."""
    if labels.dim() != 2:
        raise ValueError(f"labels must be [B, T], got shape {tuple(labels.shape)}")
    digit = {t: d for d, t in enumerate(_check_digit_ids(digit_token_ids))}
    opens, seps, closes, spaces = set(open_ids), set(sep_ids), set(close_ids), set(space_ids)
    out: list[Coordinate] = []
    for b, row in enumerate(labels.tolist()):
        t, n = 0, len(row)
        while t < n:
            if row[t] not in opens:
                t += 1
                continue
            spans: list[tuple[int, ...]] = []
            k = t + 1
            for i, want_after in enumerate((seps, closes)):
                while k < n and row[k] in spaces:
                    k += 1
                start = k
                while k < n and row[k] in digit:
                    k += 1
                end = k
                while k < n and row[k] in spaces:
                    k += 1
                if end == start or k >= n or row[k] not in want_after:
                    break
                spans.append(tuple(range(start, end)))
                k += 1
                if i == 1:
                    for span in spans:
                        value = int("".join(str(digit[row[p]]) for p in span))
                        out.append(Coordinate(b, span, value))
            t = k if len(spans) == 2 else t + 1
    return out


def _logit_rows(logits: Tensor, coords: Sequence[Coordinate], shift: bool) -> tuple[Tensor, Tensor]:
    """The logits predicting each coordinate digit ([K, V]) and each digit's coordinate index [K]."""
    b_idx, t_idx, owner = [], [], []
    for i, c in enumerate(coords):
        for p in c.positions:
            q = p - 1 if shift else p
            if not 0 <= q < logits.shape[1]:
                raise ValueError(f"coordinate digit at label position {p} has no predicting logit (shift={shift})")
            b_idx.append(c.batch)
            t_idx.append(q)
            owner.append(i)
    dev = logits.device
    rows = logits[torch.tensor(b_idx, device=dev), torch.tensor(t_idx, device=dev)]
    return rows, torch.tensor(owner, device=dev)


def expected_coordinates(
    logits: Tensor, digit_token_ids: Sequence[int], coordinates: Sequence[Coordinate], *, shift: bool = True
) -> Tensor:
    """``c_hat`` for each coordinate ([len(coordinates)], float32 at least): per digit position the
    softmax over the ten digit logits only, the expected digit ``sum_d d p(d)``, times its place
    value ``10^(n-1-k)`` for the ``k``-th of ``n`` digits, summed. Computed in float32 (float64 kept)
    whatever the logits' dtype: bf16 holds 8 significant bits, so a coordinate of 586 would round
    to 584 and errors of a few units would vanish from the loss."""
    if logits.dim() != 3:
        raise ValueError(f"logits must be [B, T, V], got shape {tuple(logits.shape)}")
    ids = _check_digit_ids(digit_token_ids)
    if not coordinates:
        return logits.new_zeros(0)
    rows, owner = _logit_rows(logits, coordinates, shift)
    wide = torch.promote_types(rows.dtype, torch.float32)
    p = torch.softmax(rows[:, torch.tensor(ids, device=logits.device)].to(wide), dim=-1)
    digits = torch.arange(10, device=logits.device, dtype=p.dtype)
    d_hat = (p * digits).sum(-1)
    place = torch.tensor(
        [10.0 ** (len(c.positions) - 1 - k) for c in coordinates for k in range(len(c.positions))],
        device=logits.device,
        dtype=p.dtype,
    )
    c_hat = logits.new_zeros(len(coordinates), dtype=p.dtype)
    return c_hat.index_add(0, owner, place * d_hat)


def coordinate_sft_loss(
    logits: Tensor,
    labels: Tensor,
    *,
    digit_token_ids: Sequence[int],
    lambda_coord: float,
    delta: float,
    coord_scale: float,
    coordinates: Sequence[Coordinate] | None = None,
    open_ids: Iterable[int] = (),
    sep_ids: Iterable[int] = (),
    close_ids: Iterable[int] = (),
    space_ids: Iterable[int] = (),
    token_weights: Tensor | None = None,
    ignore_index: int = -100,
    shift: bool = True,
) -> CoordinateSFTLoss:
    """The paper's ``L_SFT = L_wCE + lambda_coord * (1/|C|) sum_c SmoothL1_delta(c_hat/s, c/s)``.

    ``logits`` [B, T, V], ``labels`` [B, T] (``ignore_index`` where no loss). ``L_wCE`` is the
    cross-entropy of every valid label token weighted by ``token_weights`` [B, T] (default 1),
    divided by the sum of the weights. The coordinates are ``coordinates`` or, when ``None``, those
    :func:`find_coordinates` finds from ``open_ids``/``sep_ids``/``close_ids``/``space_ids``; their value ``c`` is
    the label's. ``SmoothL1_delta(a, b)`` is ``0.5 (a-b)^2 / delta`` when ``|a-b| < delta``, else
    ``|a-b| - 0.5 delta`` (``torch.nn.functional.smooth_l1_loss`` with ``beta=delta``).
    """
    if logits.dim() != 3 or labels.shape != logits.shape[:2]:
        raise ValueError(f"logits [B, T, V] and labels [B, T] disagree: {tuple(logits.shape)} vs {tuple(labels.shape)}")
    for name, v in (("lambda_coord", lambda_coord), ("delta", delta), ("coord_scale", coord_scale)):
        if not math.isfinite(v) or v < 0 or (name != "lambda_coord" and v == 0):
            raise ValueError(f"{name} = {v} must be finite and {'>= 0' if name == 'lambda_coord' else '> 0'}")
    if token_weights is not None and token_weights.shape != labels.shape:
        raise ValueError(f"token_weights shape {tuple(token_weights.shape)} must equal labels' {tuple(labels.shape)}")
    lg, lb = (logits[:, :-1], labels[:, 1:]) if shift else (logits, labels)
    w = token_weights[:, 1:] if (token_weights is not None and shift) else token_weights
    valid = lb != ignore_index
    if not bool(valid.any()):
        raise ValueError("labels have no valid token (all equal ignore_index)")
    ce = F.cross_entropy(lg.reshape(-1, lg.shape[-1]), lb.reshape(-1), ignore_index=ignore_index, reduction="none")
    weights = valid.to(ce.dtype).reshape(-1) if w is None else (w.to(ce.dtype) * valid).reshape(-1)
    wsum = weights.sum()
    if not bool(wsum > 0):
        raise ValueError("token weights of the valid label tokens sum to 0")
    wce = (ce * weights).sum() / wsum
    coords = (
        list(coordinates)
        if coordinates is not None
        else find_coordinates(labels, digit_token_ids, open_ids, sep_ids, close_ids, space_ids)
    )
    if not coords:
        zero = wce.new_zeros(())
        return CoordinateSFTLoss(wce, wce, zero, 0)
    c_hat = expected_coordinates(logits, digit_token_ids, coords, shift=shift)
    c = torch.tensor([float(x.value) for x in coords], device=logits.device, dtype=c_hat.dtype)
    coord = F.smooth_l1_loss(c_hat / coord_scale, c / coord_scale, beta=delta, reduction="mean")
    return CoordinateSFTLoss(wce + lambda_coord * coord, wce, coord, len(coords))


def token_logprobs(logits: Tensor, tokens: Tensor, *, shift: bool = True) -> Tensor:
    """``log pi(tokens[:, t] | ...)`` per token, [B, T] (with ``shift``, column 0 has no predicting
    logit and is 0: mask it out)."""
    if logits.dim() != 3 or tokens.shape != logits.shape[:2]:
        raise ValueError(f"logits [B, T, V] and tokens [B, T] disagree: {tuple(logits.shape)} vs {tuple(tokens.shape)}")
    logp = torch.log_softmax(logits.float(), dim=-1)
    if not shift:
        return logp.gather(-1, tokens.unsqueeze(-1)).squeeze(-1)
    out = logp[:, :-1].gather(-1, tokens[:, 1:].unsqueeze(-1)).squeeze(-1)
    return F.pad(out, (1, 0))


def sampled_token_kl(ref_logprobs: Tensor, logprobs: Tensor) -> Tensor:
    """The paper's sampled-token KL proxy ``exp(Delta) - Delta - 1``, ``Delta = log pi_SFT - log
    pi_theta``, per token (>= 0, 0 where the two agree)."""
    d = ref_logprobs - logprobs
    return torch.exp(d) - d - 1.0


def gear_policy_loss(
    logprobs: Tensor,
    old_logprobs: Tensor,
    ref_logprobs: Tensor,
    advantages: Tensor,
    mask: Tensor,
    *,
    clip_eps: float = GEAR_CLIP_EPS,
    beta: float = GEAR_BETA,
) -> GearLoss:
    """The GEAR objective over a batch of ``B`` sampled outputs (all groups of the step together).

    ``logprobs`` [B, T]: ``log pi_theta`` of each sampled token (with gradient); ``old_logprobs`` of
    the sampling policy and ``ref_logprobs`` of the frozen SFT policy (no gradient needed);
    ``advantages`` [B] the group-relative ``A_i`` (``gvln.gear.advantages``); ``mask`` [B, T] the
    output's tokens (1/True) versus prompt and padding.

    ``policy = -(1/B) sum_i (1/|y_i|) sum_j min(rho A_i, clip(rho, 1-eps, 1+eps) A_i)`` with
    ``rho = exp(logprobs - old_logprobs)`` (for equal-size groups the mean over outputs is the mean
    over anchors of ``1/G sum_i``), and ``kl`` the mean of :func:`sampled_token_kl` over every valid
    token of the batch (the paper's ``E_{x,{y_i},j}``). Every output needs at least one token.
    """
    if logprobs.dim() != 2:
        raise ValueError(f"logprobs must be [B, T], got shape {tuple(logprobs.shape)}")
    for name, t in (("old_logprobs", old_logprobs), ("ref_logprobs", ref_logprobs), ("mask", mask)):
        if t.shape != logprobs.shape:
            raise ValueError(f"{name} shape {tuple(t.shape)} must equal logprobs' {tuple(logprobs.shape)}")
    if advantages.shape != logprobs.shape[:1]:
        raise ValueError(f"advantages shape {tuple(advantages.shape)} must be [B] = ({logprobs.shape[0]},)")
    if not (0.0 < clip_eps < 1.0):
        raise ValueError(f"clip_eps = {clip_eps} must be in (0, 1)")
    if not (math.isfinite(beta) and beta >= 0.0):
        raise ValueError(f"beta = {beta} must be finite and >= 0")
    m = mask.to(logprobs.dtype)
    lengths = m.sum(-1)
    if bool((lengths == 0).any()):
        empty = torch.nonzero(lengths == 0).flatten().tolist()
        raise ValueError(f"outputs {empty} have no valid token in mask")
    # Masked entries may hold anything (even -inf from padding): zero them before any arithmetic,
    # so neither the loss nor its gradient can see them.
    valid = m > 0
    lp = torch.where(valid, logprobs, torch.zeros_like(logprobs))
    old = torch.where(valid, old_logprobs.detach(), torch.zeros_like(lp))
    ref = torch.where(valid, ref_logprobs.detach(), torch.zeros_like(lp))
    ratio = torch.exp(lp - old)
    a = advantages.detach().to(lp.dtype).unsqueeze(-1)
    surrogate = torch.minimum(ratio * a, torch.clamp(ratio, 1.0 - clip_eps, 1.0 + clip_eps) * a) * m
    policy = -((surrogate.sum(-1) / lengths).mean())
    kl = (sampled_token_kl(ref, lp) * m).sum() / m.sum()
    with torch.no_grad():
        clipped = ((ratio < 1.0 - clip_eps) | (ratio > 1.0 + clip_eps)) & valid
        clip_fraction = clipped.to(logprobs.dtype).sum() / m.sum()
    return GearLoss(policy + beta * kl, policy, kl, clip_fraction)
