"""gvln.gear.RewardFunction called the way TRL's GRPOTrainer calls reward functions returns the Rust
reward's numbers (through independent binding paths: the direct score call and the Grounded env's
own step reward), and gvln.gear.compute_score works with verl's call."""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import gvln
import gvln.gear
from gvln import _core
from gvln.envs import decision_config_json

KW: dict[str, Any] = {"houses": 2, "episodes_per_house": 2, "vocab_houses": 2}


@pytest.fixture(scope="module")
def live() -> _core.GearAnchorSet:
    return _core.GearAnchorSet.from_live(decision_config_json("grounded", KW), 3, 1, 5, 2)


def trl_call(reward_func: Any, rows: list[dict[str, Any]], completions: list[Any], g: int) -> list[float]:
    """TRL's ``GRPOTrainer._calculate_rewards`` call, reproduced: every dataset column but
    ``prompt``/``completion``/``completion_ids`` repeated per generation, plus ``trainer_state``,
    ``log_extra`` and ``log_metric``."""
    inputs = [row for row in rows for _ in range(g)]
    prompts = [x["prompt"] for x in inputs]
    keys = [k for k in inputs[0] if k not in ("prompt", "completion", "completion_ids")]
    reward_kwargs: dict[str, Any] = {k: [x[k] for x in inputs] for k in keys}
    logged: dict[str, list[Any]] = {}
    reward_kwargs["trainer_state"] = None
    reward_kwargs["log_extra"] = lambda col, vals: logged.setdefault(col, []).extend(vals)
    reward_kwargs["log_metric"] = lambda name, value: None
    completion_ids = [[1, 2, 3] for _ in completions]
    out = reward_func(prompts=prompts, completions=completions, completion_ids=completion_ids, **reward_kwargs)
    assert len(out) == len(prompts) and all(isinstance(x, float) for x in out)
    assert len(logged["gear_invalid"]) == len(prompts)
    return list(out)


def test_trl_shaped_call_returns_the_rust_numbers(live: _core.GearAnchorSet) -> None:
    rf = gvln.gear.RewardFunction(anchors=live)
    assert rf.__name__ == "gear_reward"
    g = 3
    rows = [{"prompt": [{"role": "user", "content": "p"}], "anchor_id": aid, "split": "train"} for aid in live.ids]
    golds = [live.gold_text(i) or "" for i in range(len(live))]
    texts = [t for gold in golds for t in (gold, "nonsense", gold.replace("MOVE", "TURN"))]
    # conversational completions (lists of message dicts) and standard ones (str)
    conv = [[{"role": "assistant", "content": t}] for t in texts]
    for completions in (texts, conv):
        got = trl_call(rf, rows, completions, g)
        want = [live.score(i // g, t)["total"] for i, t in enumerate(texts)]
        assert got == want
    assert got[1] == -1.0


def test_reward_equals_the_grounded_env_step_reward(live: _core.GearAnchorSet) -> None:
    # The anchors were taken along env 0's oracle path from seed 5 (the states GEAR retains, ids
    # "env0.ep{episode}.d{decision}"): replaying that path in the env, its step reward for the gold
    # text at each of those states is the reward function's number at the same anchor.
    env = gvln.GroundedEnv(env_id=0, **KW)
    _, info = env.reset(seed=5)
    rf = gvln.gear.RewardFunction(anchors=live)
    ids, j, k = live.ids, 0, 0
    for _ in range(300):
        if j == len(ids):
            break
        gold = env.gold_text()
        here = f"env0.ep{info['episode_id']}.d{k}"
        _, r_env, term, trunc, info = env.step(gold)
        k += 1
        if here == ids[j]:
            assert gold == live.gold_text(j)
            (r_fn,) = rf(prompts=["p"], completions=[gold], anchor_id=[here])
            assert r_env == pytest.approx(r_fn, abs=1e-6)  # float32 step reward vs float64
            assert info["gear"]["total"] == r_fn
            assert info["gear"]["anchor_retained"] is True
            j += 1
        if term or trunc:
            _, info = env.reset()  # as the anchor collection does
            k = 0
    assert j == len(ids), f"matched {j} of {len(ids)} anchors along the path"


def test_real_trl_reward_call_shape_if_installed(live: _core.GearAnchorSet) -> None:
    trl = pytest.importorskip("trl")
    from trl.trainer import grpo_trainer

    src = inspect.getsource(grpo_trainer.GRPOTrainer._calculate_rewards)
    # the call this test emulates is the one TRL makes
    assert "reward_func(" in src and "completion_ids=completion_ids_list" in src and "**reward_kwargs" in src
    assert '"prompt", "completion", "completion_ids"' in src
    from trl.trainer.utils import get_callable_name  # type: ignore[attr-defined]

    assert get_callable_name(gvln.gear.RewardFunction(anchors=live)) == "gear_reward"
    assert trl.__version__


def test_verl_compute_score(live: _core.GearAnchorSet, tmp_path: Path) -> None:
    d = tmp_path / "export" / "gear"
    live.save(str(d))
    gold = live.gold_text(0) or ""
    want = live.score(0, gold)
    # verl's naive reward manager: compute_score(data_source=..., solution_str=..., ground_truth=..., extra_info=...)
    out = gvln.gear.compute_score(
        data_source="gvln/gear",
        solution_str=gold,
        ground_truth={"action": {"action": "MOVE"}, "subtask": "x"},
        extra_info={"anchor_id": live.ids[0], "gear_set_dir": str(d)},
    )
    assert out["score"] == want["total"] and out["invalid"] == 0.0 and out["r_act"] == want["r_act"]
    assert all(isinstance(v, float) for v in out.values())
    # the export's own row shape: extra_info {"anchor_id", "gear_set": "gear"} relative to $GVLN_GEAR_ROOT
    import os

    os.environ["GVLN_GEAR_ROOT"] = str(tmp_path / "export")
    try:
        out2 = gvln.gear.compute_score("gvln/gear", "junk", None, {"anchor_id": live.ids[0], "gear_set": "gear"})
    finally:
        del os.environ["GVLN_GEAR_ROOT"]
    assert out2["score"] == -1.0 and out2["invalid"] == 1.0
    # anchor index 0 is an anchor, not a missing id
    out0 = gvln.gear.compute_score("gvln/gear", gold, None, {"anchor_id": 0, "gear_set_dir": str(d)})
    assert out0["score"] == want["total"]
    with pytest.raises(gvln.InvalidInputError, match="anchor id"):
        gvln.gear.compute_score("gvln/gear", gold, None, {"gear_set_dir": str(d)})
    rf = gvln.gear.RewardFunction(d.parent)  # the export root works too
    assert rf(completions=[gold], anchor_id=[live.ids[0]]) == [want["total"]]
    with pytest.raises(gvln.InvalidInputError, match="anchor_id"):
        rf(completions=[gold])
    assert np.isfinite(out["score"])
