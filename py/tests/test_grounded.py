"""gvln/Grounded-v0: checker, make/make_vec, vectorized == single, R_invalid with its reason, the
GEAR reward of the oracle's own output, prompts, errors."""

from __future__ import annotations

import json
import warnings
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gvln

KW: dict[str, Any] = {"houses": 2, "episodes_per_house": 2, "vocab_houses": 2}


def test_check_env() -> None:
    env = gymnasium.make("gvln/Grounded-v0", disable_env_checker=True, render_mode="rgb_array", **KW).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=False)


def test_action_space_is_text_with_the_protocol_charset() -> None:
    env = gvln.GroundedEnv(**KW)
    space = env.action_space
    assert isinstance(space, gymnasium.spaces.Text) and space.max_length >= 4096
    env.reset(seed=5)
    gold = env.gold_text()
    assert space.contains(gold), "the protocol's own text is in the space"
    assert space.contains("")  # a malformed (empty) output is still an action


@pytest.mark.parametrize(
    "text,code",
    [
        ("", "empty"),
        ("MOVE to the sofa", "missing_think"),
        ("<think>fine</think>", "missing_json"),
        ('<think>ok</think>\n{"subtask": "s", "action": "FLY"}', "unknown_action"),
    ],
)
def test_malformed_text_is_r_invalid_with_a_reason_and_no_motion(text: str, code: str) -> None:
    env = gvln.GroundedEnv(**KW)
    obs0, info0 = env.reset(seed=2)
    obs, r, term, trunc, info = env.step(text)
    assert r == -1.0 and not term and not trunc
    g = info["gear"]
    assert g["invalid"] is True and g["total"] == -1.0
    assert g["invalid_reason"]["code"] == code and g["invalid_reason"]["message"]
    assert info["decision"]["idle"] and info["decision"]["primitive_steps"] == 1
    assert np.array_equal(obs["depth"], obs0["depth"]), "nothing moved"
    assert info["geodesic_distance"] == info0["geodesic_distance"]


def test_oracle_text_scores_as_a_correct_decision_and_moves() -> None:
    env = gvln.GroundedEnv(**KW)
    env.reset(seed=5)
    prompt = env.prompt()
    assert [m["role"] for m in prompt][:2] == ["system", "user"]
    assert any(p.get("type") == "image_url" for p in prompt[-1]["content"])
    gold = env.gold_text()
    _, r, _, _, info = env.step(gold)
    g = info["gear"]
    assert g["invalid_reason"] is None and g["r_act"] == 1.0 and g["r_task"] == 1.0 and g["decision_correct"]
    assert r == pytest.approx(g["total"], abs=1e-6)
    assert info["decision"]["primitive_steps"] >= 1


def _run(env_ids: list[int], seed: int, steps: int) -> tuple[list[Any], list[Any]]:
    """Per env: rewards and depth frames, alternating the oracle's text and garbage."""
    rewards, frames = [], []
    for i in env_ids:
        env = gvln.GroundedEnv(env_id=i, max_episode_steps=60, **KW)
        obs, _ = env.reset(seed=seed + i)
        rs, fs, done = [0.0], [obs["depth"]], False
        for t in range(steps):
            if done:
                obs, _ = env.reset()
                rs.append(0.0)
                fs.append(obs["depth"])
                done = False
                continue
            gold = env.gold_text()  # asked every step, as the vector run asks gold_texts()
            text = gold if t % 3 != 2 else "garbage"
            obs, r, term, trunc, _ = env.step(text)
            rs.append(r)
            fs.append(obs["depth"])
            done = term or trunc
        rewards.append(rs)
        frames.append(fs)
    return rewards, frames


def test_vectorized_equals_single() -> None:
    n, steps, seed = 2, 5, 30
    venv = gymnasium.make_vec("gvln/Grounded-v0", num_envs=n, copy=True, max_episode_steps=60, **KW)
    inner = venv.unwrapped
    assert isinstance(inner, gvln.GroundedVectorEnv)
    obs, _ = venv.reset(seed=seed)
    vr, vf = [[0.0] for _ in range(n)], [[obs["depth"][i]] for i in range(n)]
    for t in range(steps):
        golds = inner.gold_texts()
        texts = [g if t % 3 != 2 else "garbage" for g in golds]
        obs, r, term, trunc, infos = venv.step(texts)
        for i in range(n):
            vr[i].append(float(r[i]))
            vf[i].append(obs["depth"][i])
        if t % 3 == 2:
            for i in np.flatnonzero(infos["_gear"]):
                assert infos["gear"][i]["invalid_reason"]["code"] == "missing_think"
    sr, sf = _run(list(range(n)), seed, steps)
    for i in range(n):
        assert vr[i] == sr[i], i
        for t in range(steps + 1):
            assert np.array_equal(vf[i][t], sf[i][t]), (i, t)


def test_bad_actions_raise_the_right_errors() -> None:
    env = gvln.GroundedEnv(**KW)
    env.reset(seed=0)
    with pytest.raises(gvln.ShapeError, match="str"):
        env.step(3)
    venv = gvln.GroundedVectorEnv(num_envs=2, **KW)
    venv.reset(seed=0)
    with pytest.raises(gvln.ShapeError, match="2 str"):
        venv.step(["only one"])
    # a lone surrogate cannot reach the parser: invalid input naming where, not a shape error
    with pytest.raises(gvln.InvalidInputError, match=r"the action is not valid Unicode: .*'\\ud800' at index 7"):
        env.step("<think>\ud800")
    with pytest.raises(gvln.InvalidInputError, match=r"action 1 is not valid Unicode: .* at index 0"):
        venv.step(["fine", "\udfff tail"])
    with pytest.raises(gvln.ConfigError, match="gear"):
        gvln.GroundedEnv(gear={"eps_a": -1.0}, **KW)
    with pytest.raises(gvln.ConfigError, match="no_such"):
        gvln.GroundedEnv(gear={"no_such": 1}, **KW)
    assert json.loads(venv._core.prompt_json(0))[0]["role"] == "system"


def _gold_run(**kw: Any) -> list[dict[str, Any]]:
    """The GEAR terms of every gold decision of one episode followed to its end."""
    env = gvln.GroundedEnv(houses=4, episodes_per_house=2, vocab_houses=2, max_episode_steps=300, **kw)
    env.reset(seed=1)
    out, done = [], False
    while not done:
        _, _, term, trunc, info = env.step(env.gold_text())
        out.append(info["gear"])
        done = term or trunc
    return out


def test_the_gold_is_never_a_hallucination_a_copy_or_a_false_motion() -> None:
    run = _gold_run()
    for g in run:
        assert not g["h_t"] and g["rho_cross"] < 0.85 and g["p_motion"] == 0.0, g
    # a partial oracle dict keeps the grounded default (front-panel MOVE targets)
    assert _gold_run(oracle={"reach_m": 1.0}) == run
    # the evaluation policy's whole-view mode puts this episode's first MOVE on a side panel
    assert any(g["h_t"] for g in _gold_run(oracle={"front_panel_moves": False}))


def test_anchor_retained_flags_the_states_gear_would_drop() -> None:
    # GEAR trains on a target-bearing anchor only when its gold cell is valid with Q >= 0.80, so an
    # exact copy of the gold earns R_goal = 2Q - 1 >= 0.6 exactly at the retained states (R_goal is
    # 0 for a gold without a pixel goal, which is always retained)
    run = _gold_run() + _gold_run(oracle={"front_panel_moves": False})
    assert all(isinstance(g["anchor_retained"], bool) for g in run)
    for g in run:
        if g["anchor_retained"]:
            assert g["r_goal"] >= 0.6 - 1e-6 or g["r_goal"] == 0.0, g
        else:
            assert g["r_goal"] < 0.6, g
    env = gvln.GroundedEnv(**KW)
    env.reset(seed=0)
    _, _, _, _, info = env.step("not the protocol")
    assert info["gear"]["anchor_retained"] is None
