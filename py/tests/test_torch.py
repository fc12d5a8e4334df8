"""gvln.torch: the coordinate-aware SFT objective and the GEAR policy loss against the paper's
formulas worked by hand (plain Python loops over NumPy copies, never the functions under test)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from gvln.torch import (  # noqa: E402 (after the importorskip)
    GEAR_BETA,
    GEAR_CLIP_EPS,
    Coordinate,
    bracket_token_ids,
    coordinate_sft_loss,
    digit_token_ids,
    expected_coordinates,
    find_coordinates,
    gear_policy_loss,
    space_token_ids,
    token_logprobs,
)

# A toy vocabulary: ids 0-9 are the digits '0'..'9' in a shuffled order, then markup tokens.
DIGIT_TEXT = [str(d) for d in (3, 7, 0, 9, 1, 5, 8, 2, 6, 4)]
OTHER = ["<t>", "|[", ",", "]", "]</t>", "a", "b", " ,", "[", "x", " "]
VOCAB = DIGIT_TEXT + OTHER
V = len(VOCAB)
TOK = {t: i for i, t in enumerate(VOCAB)}
DIGITS = [TOK[str(d)] for d in range(10)]


class ToyTokenizer:
    def get_vocab(self) -> dict[str, int]:
        return dict(TOK)

    def decode(self, ids: list[int]) -> str:
        return "".join(VOCAB[i] for i in ids)


def encode(pieces: list[str]) -> list[int]:
    return [TOK[p] for p in pieces]


def test_tokenizer_helpers() -> None:
    tok = ToyTokenizer()
    assert digit_token_ids(tok) == DIGITS
    opens, seps, closes = bracket_token_ids(tok)
    assert sorted(opens) == sorted([TOK["|["], TOK["["]])
    assert sorted(seps) == sorted([TOK[","], TOK[" ,"]])
    assert sorted(closes) == sorted([TOK["]"], TOK["]</t>"]])

    class NoDigit(ToyTokenizer):
        def get_vocab(self) -> dict[str, int]:
            return {k: v for k, v in TOK.items() if k != "7"}

    with pytest.raises(ValueError, match="'7'"):
        digit_token_ids(NoDigit())


def labels_fixture() -> tuple[Any, list[tuple[int, list[int], int]]]:
    """Two rows with points [540,82] and [7,1000], a stray number and an unclosed bracket; the
    expected (row, positions, value) worked out by reading the pieces."""
    row0 = ["a", "|[", "5", "4", "0", ",", "8", "2", "]</t>", "3", "3", "b", "[", "1", "x"]
    row1 = ["<t>", "[", "7", " ,", "1", "0", "0", "0", "]", "a", "a", "a", "a", "a", "a"]
    labels = torch.tensor([encode(row0), encode(row1)])
    want = [(0, [2, 3, 4], 540), (0, [6, 7], 82), (1, [2], 7), (1, [4, 5, 6, 7], 1000)]
    return labels, want


def test_find_coordinates_reads_points_only() -> None:
    labels, want = labels_fixture()
    opens, seps, closes = bracket_token_ids(ToyTokenizer())
    got = find_coordinates(labels, DIGITS, opens, seps, closes)
    assert [(c.batch, list(c.positions), c.value) for c in got] == want


def test_find_coordinates_reads_the_action_json_split_at_spaces() -> None:
    # '"point": [905, 961]' under Qwen-style pre-tokenisation: ',' and ' ' are separate tokens
    row = encode(["a", "[", "9", "0", "5", ",", " ", "9", "6", "1", "]", "a", "[", " ", "7", " ", ",", "8", "]"])
    labels = torch.tensor([row])
    opens, seps, closes = bracket_token_ids(ToyTokenizer())
    spaces = space_token_ids(ToyTokenizer())
    assert spaces == [TOK[" "]]
    got = find_coordinates(labels, DIGITS, opens, seps, closes, spaces)
    assert [(list(c.positions), c.value) for c in got] == [([2, 3, 4], 905), ([7, 8, 9], 961), ([14], 7), ([17], 8)]
    assert find_coordinates(labels, DIGITS, opens, seps, closes) == []  # without space_ids: not points


def hand_expected(logits: np.ndarray, row: int, positions: list[int], shift: bool) -> float:
    """c_hat = sum_k 10^(n-1-k) sum_d d p_k(d), p_k the softmax over the ten digit logits."""
    n = len(positions)
    total = 0.0
    for k, p in enumerate(positions):
        z = [float(logits[row, p - 1 if shift else p, DIGITS[d]]) for d in range(10)]
        m = max(z)
        e = [math.exp(v - m) for v in z]
        s = sum(e)
        d_hat = sum(d * e[d] / s for d in range(10))
        total += 10 ** (n - 1 - k) * d_hat
    return total


def smooth_l1(a: float, b: float, delta: float) -> float:
    x = abs(a - b)
    return 0.5 * x * x / delta if x < delta else x - 0.5 * delta


def hand_wce(logits: np.ndarray, labels: np.ndarray, weights: np.ndarray, shift: bool) -> float:
    num = den = 0.0
    b_n, t_n = labels.shape
    for b in range(b_n):
        for t in range(1 if shift else 0, t_n):
            y = int(labels[b, t])
            if y == -100:
                continue
            z = logits[b, t - 1 if shift else t]
            m = max(z)
            lse = m + math.log(sum(math.exp(v - m) for v in z))
            num += weights[b, t] * (lse - z[y])
            den += weights[b, t]
    return num / den


@pytest.mark.parametrize("shift", [True, False])
def test_coordinate_sft_loss_matches_the_hand_formula(shift: bool) -> None:
    g = torch.Generator().manual_seed(0)
    labels, want = labels_fixture()
    labels[1, 12] = -100  # an ignored token
    logits = torch.randn(2, labels.shape[1], V, generator=g, dtype=torch.float64) * 3
    weights = torch.rand(2, labels.shape[1], generator=g, dtype=torch.float64) + 0.5
    opens, seps, closes = bracket_token_ids(ToyTokenizer())
    lam, delta, scale = 0.7, 0.05, 1000.0
    out = coordinate_sft_loss(
        logits,
        labels,
        digit_token_ids=DIGITS,
        lambda_coord=lam,
        delta=delta,
        coord_scale=scale,
        open_ids=opens,
        sep_ids=seps,
        close_ids=closes,
        token_weights=weights,
        shift=shift,
    )
    lg, lb, w = logits.numpy(), labels.numpy(), weights.numpy()
    c_hats = [hand_expected(lg, r, pos, shift) for r, pos, _ in want]
    coord = sum(smooth_l1(ch / scale, v / scale, delta) for ch, (_, _, v) in zip(c_hats, want, strict=True)) / 4
    wce = hand_wce(lg, lb, w, shift)
    assert out.num_coordinates == 4
    assert out.wce.item() == pytest.approx(wce, rel=1e-12)
    assert out.coord.item() == pytest.approx(coord, rel=1e-12)
    assert out.total.item() == pytest.approx(wce + lam * coord, rel=1e-12)
    coords = [Coordinate(r, tuple(p), v) for r, p, v in want]
    got = expected_coordinates(logits, DIGITS, coords, shift=shift)
    assert got.tolist() == pytest.approx(c_hats, rel=1e-12)


def test_expected_coordinate_of_a_confident_model_is_the_label() -> None:
    # logits putting (almost) all mass on the label digits reconstruct the coordinate
    labels, want = labels_fixture()
    logits = torch.zeros(2, labels.shape[1], V, dtype=torch.float64)
    for r, pos, _ in want:
        for p in pos:
            logits[r, p - 1, int(labels[r, p])] = 60.0
    coords = [Coordinate(r, tuple(p), v) for r, p, v in want]
    got = expected_coordinates(logits, DIGITS, coords)
    assert got.tolist() == pytest.approx([v for _, _, v in want], abs=1e-9)
    # uniform digit logits: every digit 4.5 in expectation
    flat = expected_coordinates(torch.zeros_like(logits), DIGITS, coords)
    assert flat.tolist() == pytest.approx([499.5, 49.5, 4.5, 4999.5])


def test_bf16_logits_keep_the_coordinates_exact() -> None:
    # bf16 has 8 significant bits: 586 is not representable (584 and 588 are). A confident bf16
    # model must still reconstruct 586 and see the loss of a label 2 units off.
    labels = torch.tensor([encode(["|[", "5", "8", "6", ",", "1", "0", "0", "]</t>", "a"])])
    coords = [Coordinate(0, (1, 2, 3), 586), Coordinate(0, (5, 6, 7), 100)]
    logits = torch.zeros(1, labels.shape[1], V, dtype=torch.bfloat16)
    for c in coords:
        for p in c.positions:
            logits[0, p - 1, int(labels[0, p])] = 60.0
    got = expected_coordinates(logits, DIGITS, coords)
    assert got.dtype == torch.float32
    assert got.tolist() == pytest.approx([586.0, 100.0], abs=1e-3)
    off = [Coordinate(c.batch, c.positions, c.value + 2) for c in coords]
    out = coordinate_sft_loss(
        logits, labels, digit_token_ids=DIGITS, lambda_coord=1.0, delta=1.0, coord_scale=1.0, coordinates=off
    )
    assert float(out.coord) == pytest.approx(1.5, abs=1e-3)  # SmoothL1 of 2 with delta 1: 2 - 0.5


def test_sft_gradient_reaches_only_predicting_logits() -> None:
    labels, want = labels_fixture()
    labels[:, 9:] = -100  # keep the coordinates, drop the tail from the CE
    logits = torch.randn(2, labels.shape[1], V, dtype=torch.float64, requires_grad=True)
    out = coordinate_sft_loss(
        logits,
        labels,
        digit_token_ids=DIGITS,
        lambda_coord=1.0,
        delta=0.1,
        coord_scale=1000.0,
        coordinates=[Coordinate(r, tuple(p), v) for r, p, v in want],
    )
    out.total.backward()
    assert logits.grad is not None
    # logits at t predict labels[t + 1]: rows t >= 8 predict ignored tokens and get no gradient
    assert torch.all(logits.grad[:, 8:] == 0)
    assert torch.all(logits.grad[:, :8].abs().sum(-1) > 0)
    # the coordinate term alone moves only digit logits
    logits.grad = None
    coord_only = coordinate_sft_loss(
        logits,
        torch.full_like(labels, -100).index_fill_(1, torch.tensor([1]), TOK["a"]),
        digit_token_ids=DIGITS,
        lambda_coord=1.0,
        delta=0.1,
        coord_scale=1000.0,
        coordinates=[Coordinate(r, tuple(p), v) for r, p, v in want],
    )
    (coord_only.total - coord_only.wce).backward()
    grad = logits.grad
    assert grad is not None
    non_digit = [i for i in range(V) if i not in DIGITS]
    assert torch.all(grad[..., non_digit] == 0)


def test_sft_without_coordinates_is_the_weighted_ce() -> None:
    labels = torch.tensor([encode(["a", "b", "a", "x"])])
    logits = torch.randn(1, 4, V, dtype=torch.float64)
    out = coordinate_sft_loss(logits, labels, digit_token_ids=DIGITS, lambda_coord=1.0, delta=1.0, coord_scale=1.0)
    assert out.num_coordinates == 0 and out.coord.item() == 0.0
    ref = torch.nn.functional.cross_entropy(logits[0, :-1], labels[0, 1:])
    assert out.total.item() == pytest.approx(ref.item(), rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"lambda_coord": -1.0}, "lambda_coord"),
        ({"delta": 0.0}, "delta"),
        ({"coord_scale": float("nan")}, "coord_scale"),
        ({"digit_token_ids": [0, 1, 2]}, "10 distinct"),
    ],
)
def test_sft_bad_arguments(kwargs: dict[str, Any], needle: str) -> None:
    labels, want = labels_fixture()
    args: dict[str, Any] = {
        "digit_token_ids": DIGITS,
        "lambda_coord": 1.0,
        "delta": 1.0,
        "coord_scale": 1.0,
        "coordinates": [Coordinate(r, tuple(p), v) for r, p, v in want],
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=needle):
        coordinate_sft_loss(torch.zeros(2, labels.shape[1], V), labels, **args)
    with pytest.raises(ValueError, match="disagree"):
        coordinate_sft_loss(torch.zeros(2, 3, V), labels, **{**args, **{"digit_token_ids": DIGITS}})


def hand_gear(
    lp: np.ndarray, old: np.ndarray, ref: np.ndarray, adv: np.ndarray, mask: np.ndarray, eps: float, beta: float
) -> tuple[float, float]:
    """-(1/B) sum_i 1/|y_i| sum_j min(rho A, clip(rho) A) and the token mean of exp(D)-D-1."""
    b_n, t_n = lp.shape
    seq_terms = []
    kl_sum, kl_n = 0.0, 0
    for i in range(b_n):
        tot, n = 0.0, 0
        for j in range(t_n):
            if not mask[i, j]:
                continue
            rho = math.exp(lp[i, j] - old[i, j])
            clipped = min(max(rho, 1 - eps), 1 + eps)
            tot += min(rho * adv[i], clipped * adv[i])
            n += 1
            d = ref[i, j] - lp[i, j]
            kl_sum += math.exp(d) - d - 1
            kl_n += 1
        seq_terms.append(tot / n)
    policy = -sum(seq_terms) / b_n
    return policy, kl_sum / kl_n


def gear_inputs(seed: int) -> tuple[Any, Any, Any, Any, Any]:
    g = torch.Generator().manual_seed(seed)
    b, t = 6, 7
    lp = -torch.rand(b, t, generator=g, dtype=torch.float64) * 3
    old = lp + torch.randn(b, t, generator=g, dtype=torch.float64) * 0.4  # ratios well beyond 1 +- 0.2
    ref = lp + torch.randn(b, t, generator=g, dtype=torch.float64) * 0.5
    adv = torch.randn(b, generator=g, dtype=torch.float64)
    lengths = [7, 3, 5, 1, 6, 2]
    mask = torch.zeros(b, t, dtype=torch.bool)
    for i, n in enumerate(lengths):
        mask[i, t - n :] = True  # left-padded outputs of different lengths
    return lp, old, ref, adv, mask


def test_gear_loss_matches_the_hand_formula() -> None:
    for seed in range(3):
        lp, old, ref, adv, mask = gear_inputs(seed)
        out = gear_policy_loss(lp, old, ref, adv, mask)
        pol, kl = hand_gear(lp.numpy(), old.numpy(), ref.numpy(), adv.numpy(), mask.numpy(), 0.2, 0.02)
        assert out.policy.item() == pytest.approx(pol, rel=1e-12)
        assert out.kl.item() == pytest.approx(kl, rel=1e-12)
        assert out.total.item() == pytest.approx(pol + 0.02 * kl, rel=1e-12)
        assert 0.0 < out.clip_fraction.item() < 1.0
    assert (GEAR_CLIP_EPS, GEAR_BETA) == (0.2, 0.02)  # the paper's Table of GEAR hyperparameters
    out = gear_policy_loss(lp, old, ref, adv, mask, clip_eps=0.1, beta=0.5)
    pol, kl = hand_gear(lp.numpy(), old.numpy(), ref.numpy(), adv.numpy(), mask.numpy(), 0.1, 0.5)
    assert out.total.item() == pytest.approx(pol + 0.5 * kl, rel=1e-12)


def test_gear_masked_entries_are_ignored_even_if_garbage() -> None:
    lp, old, ref, adv, mask = gear_inputs(1)
    out = gear_policy_loss(lp, old, ref, adv, mask)
    junk = [t.clone() for t in (lp, old, ref)]
    for t in junk:
        t[~mask] = float("-inf")
    lp2 = junk[0].requires_grad_(True)
    out2 = gear_policy_loss(lp2, junk[1], junk[2], adv, mask)
    assert out2.total.item() == out.total.item()
    out2.total.backward()
    assert lp2.grad is not None and torch.isfinite(lp2.grad).all()
    assert torch.all(lp2.grad[~mask] == 0)


def test_gear_gradient_is_the_hand_derivative() -> None:
    # d/dlp of -(1/B)(1/|y_i|) min(rho A, clip(rho) A): -(1/B)(1/|y_i|) rho A where the unclipped
    # term is the minimum (it is the active one), 0 where the clipped constant wins; plus the KL
    # term beta/N (1 - exp(D)) (d/dlp of exp(ref-lp) - (ref-lp) - 1).
    lp, old, ref, adv, mask = gear_inputs(2)
    x = lp.clone().requires_grad_(True)
    gear_policy_loss(x, old, ref, adv, mask).total.backward()
    assert x.grad is not None
    b_n, t_n = lp.shape
    n_tok = int(mask.sum())
    lengths = mask.sum(-1).tolist()
    want = np.zeros((b_n, t_n))
    for i in range(b_n):
        for j in range(t_n):
            if not mask[i, j]:
                continue
            rho = math.exp(lp[i, j].item() - old[i, j].item())
            a = adv[i].item()
            unclipped, clipped = rho * a, min(max(rho, 0.8), 1.2) * a
            # inside the clip range both terms are rho A; outside, the unclipped one is active
            # only while it is the smaller (else the clipped constant has no gradient)
            g = -(rho * a) / (b_n * lengths[i]) if (0.8 <= rho <= 1.2 or unclipped < clipped) else 0.0
            d = ref[i, j].item() - lp[i, j].item()
            g += 0.02 * (1 - math.exp(d)) / n_tok
            want[i, j] = g
    assert x.grad.numpy() == pytest.approx(want, rel=1e-10, abs=1e-15)
    # a clipped token with A > 0 and rho > 1.2 gets only the KL gradient
    i, j = next(
        (i, j)
        for i in range(b_n)
        for j in range(t_n)
        if mask[i, j] and adv[i] > 0 and math.exp(lp[i, j].item() - old[i, j].item()) > 1.2
    )
    d = ref[i, j].item() - lp[i, j].item()
    assert x.grad[i, j].item() == pytest.approx(0.02 * (1 - math.exp(d)) / n_tok, rel=1e-10)


def test_gear_bad_inputs() -> None:
    lp, old, ref, adv, mask = gear_inputs(0)
    with pytest.raises(ValueError, match="advantages"):
        gear_policy_loss(lp, old, ref, adv[:3], mask)
    with pytest.raises(ValueError, match="ref_logprobs"):
        gear_policy_loss(lp, old, ref[:, :2], adv, mask)
    empty = mask.clone()
    empty[2] = False
    with pytest.raises(ValueError, match=r"outputs \[2\]"):
        gear_policy_loss(lp, old, ref, adv, empty)
    with pytest.raises(ValueError, match="clip_eps"):
        gear_policy_loss(lp, old, ref, adv, mask, clip_eps=1.5)


def test_token_logprobs_is_log_softmax_at_the_next_token() -> None:
    g = torch.Generator().manual_seed(4)
    logits = torch.randn(2, 5, V, generator=g, dtype=torch.float64)
    tokens = torch.randint(0, V, (2, 5), generator=g)
    got = token_logprobs(logits, tokens)
    for b in range(2):
        assert got[b, 0].item() == 0.0
        for t in range(1, 5):
            z = logits[b, t - 1].tolist()
            m = max(z)
            lse = m + math.log(sum(math.exp(v - m) for v in z))
            assert got[b, t].item() == pytest.approx(z[int(tokens[b, t])] - lse, rel=1e-6)
