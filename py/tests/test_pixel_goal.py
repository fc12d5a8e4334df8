"""gvln/PixelGoal-v0: checker, make/make_vec, vectorized == single, in-place turn geometry, errors."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import gvln

#: The full stitched groundingvln rig (what the executor expects), two houses.
KW: dict[str, Any] = {"houses": 2, "episodes_per_house": 2, "vocab_houses": 2}


def act(kind: int, direction: int = 0, point: tuple[int, int] = (500, 850)) -> dict[str, Any]:
    return {"kind": kind, "direction": direction, "point": np.array(point, dtype=np.int64)}


def test_check_env() -> None:
    env = gymnasium.make("gvln/PixelGoal-v0", disable_env_checker=True, render_mode="rgb_array", **KW).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # advice, not a violation: the pixel goal is an integer point in [0, 1000]^2 by the protocol
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")
        check_env(env, skip_render_check=False)


def test_spaces_and_make_vec() -> None:
    env = gymnasium.make("gvln/PixelGoal-v0", **KW)
    obs, info = env.reset(seed=2)
    assert env.observation_space.contains(obs)
    assert obs["rgb"].shape == (256, 960, 3) and obs["depth"].shape == (256, 960, 1)
    a = env.action_space
    assert isinstance(a, gymnasium.spaces.Dict)
    assert a["kind"].n == 3 and a["direction"].n == 2 and a["point"].high.tolist() == [1000, 1000]
    venv = gymnasium.make_vec("gvln/PixelGoal-v0", num_envs=2, **KW)
    assert isinstance(venv.unwrapped, gvln.PixelGoalVectorEnv)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    obs, infos = venv.reset(seed=1)
    assert venv.observation_space.contains(obs)
    actions = {"kind": np.array([1, 0]), "direction": np.array([0, 0]), "point": np.array([[0, 0], [500, 850]])}
    obs, rew, term, trunc, infos = venv.step(actions)
    assert rew.shape == (2,) and term.dtype == bool
    assert infos["_decision"].all() and infos["decision"][0]["primitive_steps"] == 6
    venv.close()
    env.close()


def test_turn_is_90_degrees_in_place_and_costs_its_steps() -> None:
    env = gvln.PixelGoalEnv(**KW)
    _, info = env.reset(seed=3)
    d0 = info["geodesic_distance"]
    _, r, term, trunc, info = env.step(act(1, direction=1))
    d = info["decision"]
    # r2r_ce turns 15 degrees per primitive step: a right TURN is 6 steps, -pi/2, no translation
    assert d["primitive_steps"] == 6 and d["distance_m"] == 0.0
    assert d["heading_change_rad"] == pytest.approx(-np.pi / 2, abs=1e-4)
    assert info["geodesic_distance"] == d0
    assert r == pytest.approx(6 * -0.01, abs=1e-6) and not term and not trunc
    _, r, term, _, info = env.step(act(2))
    assert term and info["metrics"]["steps"] == 7 and info["metrics"]["decisions"] == 2


def _single_run(seed: int, env_id: int, actions: list[dict[str, Any]]) -> list[tuple[Any, ...]]:
    env = gvln.PixelGoalEnv(env_id=env_id, max_episode_steps=40, **KW)
    obs, _ = env.reset(seed=seed)
    out = [(obs, 0.0, False, False)]
    done = False
    for a in actions:
        if done:
            obs, _ = env.reset()
            out.append((obs, 0.0, False, False))
            done = False
            continue
        obs, r, term, trunc, _ = env.step(a)
        out.append((obs, r, term, trunc))
        done = term or trunc
    return out


def test_vectorized_equals_single() -> None:
    n, steps = 2, 5
    rng = np.random.default_rng(1)
    kinds = rng.integers(0, 3, size=(steps, n))
    kinds[:2] = rng.integers(0, 2, size=(2, n))  # no early STOP
    dirs = rng.integers(0, 2, size=(steps, n))
    points = np.stack([rng.integers(300, 700, size=(steps, n)), rng.integers(700, 950, size=(steps, n))], axis=-1)
    venv = gvln.PixelGoalVectorEnv(num_envs=n, num_threads=2, copy=True, max_episode_steps=40, **KW)
    obs, _ = venv.reset(seed=20)
    frames = [(obs, np.zeros(n), np.zeros(n, bool), np.zeros(n, bool))]
    for t in range(steps):
        obs, r, term, trunc, _ = venv.step({"kind": kinds[t], "direction": dirs[t], "point": points[t]})
        frames.append((obs, r, term, trunc))
    for i in range(n):
        acts = [act(int(kinds[t, i]), int(dirs[t, i]), tuple(points[t, i])) for t in range(steps)]
        single = _single_run(20 + i, i, acts)
        for t, (s, v) in enumerate(zip(single, frames, strict=True)):
            for key in s[0]:
                assert np.array_equal(s[0][key], v[0][key][i]), (i, t, key)
            assert (s[1], s[2], s[3]) == (v[1][i], v[2][i], v[3][i]), (i, t)


def test_bad_actions_raise_the_right_errors() -> None:
    env = gvln.PixelGoalEnv(**KW)
    with pytest.raises(gvln.InvalidInputError, match="reset"):
        env.step(act(2))
    env.reset(seed=0)
    with pytest.raises(gvln.InvalidInputError, match=r"outside \[0, 1000\]"):
        env.step(act(0, point=(1001, 5)))
    with pytest.raises(gvln.InvalidInputError, match="kind 3"):
        env.step(act(3))
    with pytest.raises(gvln.InvalidInputError, match="direction 2"):
        env.step(act(1, direction=2))
    with pytest.raises(gvln.ShapeError, match=r"point has shape \(3,\)"):
        env.step({"kind": 0, "direction": 0, "point": np.array([1, 2, 3])})
    with pytest.raises(gvln.ShapeError, match="lacks"):
        env.step({"kind": 0})
    with pytest.raises(ValueError):
        env.step(1)
    venv = gvln.PixelGoalVectorEnv(num_envs=2, **KW)
    venv.reset(seed=0)
    with pytest.raises(gvln.ShapeError, match=r"point has shape \(2, 3\), expected \(2, 2\)"):
        venv.step({"kind": np.array([1, 1]), "direction": np.array([0, 0]), "point": np.zeros((2, 3), np.int64)})
    with pytest.raises(gvln.ShapeError, match="dtype float64"):
        venv.step({"kind": np.array([1.0, 1.0]), "direction": np.array([0, 0]), "point": np.zeros((2, 2), np.int64)})
    # a cast would run kind 1.9 as TURN and a NaN point as a huge integer: floats are refused
    with pytest.raises(gvln.ShapeError, match=r"actions\[0\]\['kind'\] must be integers, found dtype float64"):
        venv.step([act(1) | {"kind": 1.9}, act(1)])
    with pytest.raises(gvln.ShapeError, match="point must be integers"):
        env.step({"kind": 0, "direction": 0, "point": np.array([np.nan, 500.0])})
    with pytest.raises(gvln.ShapeError, match=r"unknown keys \['bogus'\]"):
        env.step(act(0) | {"bogus": 1})
    with pytest.raises(gvln.ShapeError, match=r"actions\[1\] has unknown keys \['bogus'\]"):
        venv.step([act(1), act(1) | {"bogus": 1}])
    with pytest.raises(gvln.ShapeError, match=r"lacks \['direction'\]"):
        venv.step({"kind": np.array([1, 1]), "point": np.zeros((2, 2), np.int64)})
    with pytest.raises(gvln.ConfigError, match="executor.cell_m"):
        gvln.PixelGoalEnv(executor={"cell_m": 0.0}, **KW)
