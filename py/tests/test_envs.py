"""gymnasium API: checkers, registration, vectorized == single-env steps, reset_mask, infos."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import gvln

from conftest import NAV_KW, POINT_KW


@pytest.mark.parametrize("env_id,kw", [("gvln/Nav-v0", NAV_KW), ("gvln/PointNav-v0", POINT_KW)])
def test_gymnasium_check_env(env_id: str, kw: dict[str, Any]) -> None:
    # through make() so the env has a spec and every render mode is checked too
    env = gymnasium.make(env_id, disable_env_checker=True, render_mode="rgb_array", **kw).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=False)


@pytest.mark.parametrize("env_id,kw", [("gvln/Nav-v0", NAV_KW), ("gvln/PointNav-v0", POINT_KW)])
def test_registered_make_and_make_vec(env_id: str, kw: dict[str, Any]) -> None:
    env = gymnasium.make(env_id, **kw)
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    assert "episode_id" in info
    venv = gymnasium.make_vec(env_id, num_envs=3, **kw)
    assert isinstance(venv.unwrapped, gvln.GvlnVectorEnv)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    obs, infos = venv.reset(seed=1)
    assert venv.observation_space.contains(obs)
    obs, rew, term, trunc, infos = venv.step(np.array([1, 2, 3]))
    assert rew.shape == (3,) and term.dtype == bool and trunc.shape == (3,)
    assert infos["_env_id"].all() and list(infos["env_id"]) == [0, 1, 2]
    venv.close()
    env.close()


def test_nav_observation_contents(nav_kw: dict[str, Any]) -> None:
    env = gvln.NavEnv(**nav_kw)
    obs, info = env.reset(seed=3)
    assert obs["rgb"].shape == (256, 256, 3) and obs["rgb"].dtype == np.uint8
    assert obs["depth"].shape == (256, 256, 1) and obs["depth"].dtype == np.float32
    vocab = env.vocabulary
    assert vocab is not None and vocab[0] == "<pad>"
    # token ids decode to the instruction's words (R2R tokenizer: lowercase, punctuation split)
    ids = [int(t) for t in obs["instruction"] if t != 0]
    words = [vocab[i] for i in ids]
    text = info["instruction"].lower()
    assert all(w in text or w == "<unk>" for w in words), (words, text)
    assert len(ids) >= 10
    assert obs["depth"].max() > 0.1  # the house is visible


def _run_single(kind: type, kw: dict[str, Any], env_id: int, seed: int, actions: list[int]) -> list[tuple]:
    env = kind(env_id=env_id, **kw)
    obs, _ = env.reset(seed=seed)
    out = [(obs, 0.0, False, False)]
    done = False
    for a in actions:
        if done:  # NEXT_STEP autoreset by hand
            obs, _ = env.reset()
            out.append((obs, 0.0, False, False))
            done = False
            continue
        obs, r, term, trunc, _ = env.step(a)
        out.append((obs, r, term, trunc))
        done = term or trunc
    return out


@pytest.mark.parametrize(
    "kind,vkind,kw", [(gvln.NavEnv, gvln.NavVectorEnv, NAV_KW), (gvln.PointNavEnv, gvln.PointNavVectorEnv, POINT_KW)]
)
@pytest.mark.parametrize("n", [1, 3])  # one env on two threads: its panels render in parallel
def test_vectorized_equals_single(kind: type, vkind: type, kw: dict[str, Any], n: int) -> None:
    steps = 14
    kw = {**kw, "max_episode_steps": 5}
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 4, size=(steps, n))
    venv = vkind(num_envs=n, num_threads=2, copy=True, **kw)
    obs, _ = venv.reset(seed=10)
    frames = [(obs, np.zeros(n), np.zeros(n, bool), np.zeros(n, bool))]
    for t in range(steps):
        obs, r, term, trunc, _ = venv.step(actions[t])
        frames.append((obs, r, term, trunc))
    for i in range(n):
        single = _run_single(kind, kw, i, 10 + i, [int(a) for a in actions[:, i]])
        for t, (s, v) in enumerate(zip(single, frames, strict=True)):
            for key in s[0]:
                assert np.array_equal(s[0][key], v[0][key][i]), (i, t, key)
            assert s[1] == v[1][i] and s[2] == v[2][i] and s[3] == v[3][i], (i, t)


def test_views_are_zero_copy_and_copy_option(point_kw: dict[str, Any]) -> None:
    venv = gvln.PointNavVectorEnv(num_envs=2, **point_kw)
    obs1, _ = venv.reset(seed=0)
    obs2, *_ = venv.step(np.array([1, 1]))
    assert np.shares_memory(obs1["goal"], obs2["goal"])  # views on the same buffer
    assert obs1["goal"].base is not None
    cvenv = gvln.PointNavVectorEnv(num_envs=2, copy=True, **point_kw)
    c1, _ = cvenv.reset(seed=0)
    c2, *_ = cvenv.step(np.array([1, 1]))
    assert not np.shares_memory(c1["goal"], c2["goal"])


def test_reset_mask_and_next_step_autoreset(point_kw: dict[str, Any]) -> None:
    venv = gvln.PointNavVectorEnv(num_envs=2, copy=True, **point_kw)
    venv.reset(seed=0)
    obs, *_ = venv.step(np.array([1, 1]))
    obs2, infos = venv.reset(options={"reset_mask": np.array([True, False])})
    assert np.array_equal(obs2["goal"][1], obs["goal"][1])
    assert infos["_episode_id"].tolist() == [True, False]
    # STOP ends env 0; the next step resets it: reward 0, flags false, action ignored
    _, r, term, _, infos = venv.step(np.array([0, 1]))
    assert term.tolist() == [True, False] and infos["_success"].tolist() == [True, False]
    _, r, term, trunc, infos = venv.step(np.array([1, 1]))
    assert r[0] == 0.0 and not term[0] and not trunc[0]
    assert infos["_episode_id"].tolist() == [True, False]
    with pytest.raises(gvln.ConfigError, match="reset_mask"):
        venv.reset(options={"bogus": 1})


def _ground_truth_episode(env: Any, seed: int) -> dict[str, Any]:
    """Reset with ``seed``, play the generator's verified actions; assert the episode ends in a
    success whose rewards telescope: (d0 - d_T) - 0.01 per step + 2.5 success bonus. The last info."""
    _, info = env.reset(seed=seed)
    d0 = info["geodesic_distance"]
    total, steps = 0.0, 0
    for a in env.ground_truth_actions():
        _, r, term, trunc, info = env.step(a)
        total += r
        steps += 1
    assert term and not trunc and info["success"]
    expect = (d0 - info["geodesic_distance"]) - 0.01 * steps + 2.5
    assert abs(total - expect) < 1e-3
    return dict(info)


def test_single_env_does_not_step_past_the_episode_end(point_kw: dict[str, Any]) -> None:
    # the batch underneath autoresets on the next step; a single env must say so instead of
    # dropping the action and starting a new episode without reset()
    env = gvln.PointNavEnv(**point_kw)
    _, info = env.reset(seed=0)
    _, _, term, _, _ = env.step(0)
    assert term
    with pytest.raises(gvln.InvalidInputError, match=r"call reset\(\) before step\(\)"):
        env.step(1)
    _, again = env.reset(seed=0)
    assert again["episode_id"] == info["episode_id"]
    env.step(1)


def test_point_nav_vector_render_is_rgb_frames(point_kw: dict[str, Any]) -> None:
    venv = gymnasium.make_vec("gvln/PointNav-v0", num_envs=2, render_mode="rgb_array", **point_kw)
    venv.reset(seed=0)
    frames = venv.render()
    single = gvln.PointNavEnv(render_mode="rgb_array", **point_kw)
    single.reset(seed=0)
    assert frames is not None and len(frames) == 2
    assert frames[0].dtype == np.uint8 and frames[0].shape == (64, 64, 3)
    assert np.array_equal(frames[0], single.render())
    venv.close()


def test_oracle_episode_reward_and_success(nav_kw: dict[str, Any]) -> None:
    env = gvln.PointNavEnv(**{k: v for k, v in nav_kw.items() if k not in ("rig", "vocab_houses")})
    assert _ground_truth_episode(env, seed=4)["spl"] > 0


def test_info_levels(point_kw: dict[str, Any]) -> None:
    full = gvln.PointNavVectorEnv(num_envs=2, **point_kw)
    lean = gvln.PointNavVectorEnv(num_envs=2, info_level="minimal", **point_kw)
    full.reset(seed=0)
    lean.reset(seed=0)
    _, _, _, _, fi = full.step(np.array([0, 1]))
    ob, r, _, _, li = lean.step(np.array([0, 1]))
    assert "geodesic_distance" in fi and "geodesic_distance" not in li and "env_id" not in li
    assert li["_success"].tolist() == fi["_success"].tolist() == [True, False]  # episode ends still reported
    assert not fi["env_id"].flags.writeable and fi["env_id"].tolist() == [0, 1]
    with pytest.raises(gvln.ConfigError, match="info_level"):
        gvln.PointNavVectorEnv(num_envs=1, info_level="some", **point_kw)


def test_nav_on_two_storey_houses_passes_check_env_and_succeeds_across_floors() -> None:
    # storeys=2 reaches the Rust generator through the keyword arguments: check_env on a house
    # with stairs, then the verified ground-truth actions of a cross-floor episode end on the
    # goal's floor with a success and telescoping rewards on the layered geodesic.
    kw = dict(NAV_KW, storeys=2, cross_floor_fraction=1.0)
    env = gymnasium.make("gvln/Nav-v0", disable_env_checker=True, **kw).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
    _ground_truth_episode(env, seed=2)
    with pytest.raises(gvln.ConfigError, match="storeys"):
        gvln.NavEnv(**dict(NAV_KW, storeys=3))
