"""Bad arguments raise the right class of the gvln exception tree with a useful message."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

import gvln
import gvln.gear


def test_tree() -> None:
    for cls in (gvln.ConfigError, gvln.ShapeError, gvln.InvalidInputError):
        assert issubclass(cls, gvln.GvlnError) and issubclass(cls, ValueError)
    assert issubclass(gvln.GvlnIOError, OSError)
    assert issubclass(gvln.SimulationError, gvln.GvlnError) and not issubclass(gvln.SimulationError, ValueError)
    assert issubclass(gvln.GvlnError, Exception)


@pytest.mark.parametrize(
    "kw,field",
    [
        ({"task": "r2r"}, "task"),
        ({"rig": "fisheye"}, "rig"),
        ({"split": "valunseen"}, "val_unseen"),
        ({"depth_noise": "kinect"}, "depth_noise"),
        ({"houses": 0}, "houses"),
        ({"max_episode_steps": -1}, "max_episode_steps"),
        ({"no_such_field": 1}, "no_such_field"),
        ({"reward": {"success_bonus": "big"}}, "reward.success_bonus"),
        # sizes that would abort on an allocation or stall construction for hours are bounded
        ({"max_instruction_tokens": 10**12, "rig": "r2r_ce"}, r"max_instruction_tokens.*1\.\.=8192"),
        ({"episodes_per_house": 10**6}, r"episodes_per_house.*1\.\.=10000"),
        ({"vocab_houses": 10**9}, "vocab_houses"),
    ],
)
def test_config_errors(kw: dict[str, Any], field: str) -> None:
    cls = gvln.NavEnv if "max_instruction_tokens" in kw else gvln.PointNavEnv
    with pytest.raises(gvln.ConfigError, match=field):
        cls(**kw)


def test_action_errors(point_kw: dict[str, Any]) -> None:
    venv = gvln.PointNavVectorEnv(num_envs=2, **point_kw)
    venv.reset(seed=0)
    with pytest.raises(gvln.ShapeError, match=r"shape \(3,\), expected \(2,\)"):
        venv.step(np.array([1, 1, 1]))
    with pytest.raises(gvln.ShapeError, match="dtype float64"):
        venv.step(np.array([1.0, 1.0]))
    with pytest.raises(gvln.InvalidInputError, match=r"actions\[1\] = 7"):
        venv.step(np.array([1, 7]))
    with pytest.raises(gvln.ShapeError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.array([True])})
    env = gvln.PointNavEnv(**point_kw)
    with pytest.raises(gvln.InvalidInputError, match="reset"):
        env.step(1)  # before reset
    env.reset(seed=0)
    with pytest.raises(gvln.ShapeError):
        env.step(np.array([1, 2]))
    with pytest.raises(ValueError):  # plain `except ValueError` catches it too
        env.step(9)


def test_vector_env_arguments(point_kw: dict[str, Any]) -> None:
    # numpy integer seeds work like ints; other seeds, render modes and env counts are ConfigErrors
    venv = gvln.PointNavVectorEnv(num_envs=2, **point_kw)
    a, _ = venv.reset(seed=np.int64(3))
    a = {k: v.copy() for k, v in a.items()}
    b, _ = venv.reset(seed=3)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    with pytest.raises(gvln.ConfigError, match="seed"):
        venv.reset(seed=1.5)  # type: ignore[arg-type]
    with pytest.raises(gvln.ConfigError, match="render_mode"):
        gvln.PointNavVectorEnv(num_envs=1, render_mode="bogus", **point_kw)
    with pytest.raises(gvln.ConfigError, match="num_envs"):
        gvln.PointNavVectorEnv(num_envs=-1, **point_kw)
    # flags are fresh arrays even when observations are views (copy=False, the default)
    term0 = venv.step(np.array([1, 1]))[2]
    kept = term0.copy()
    venv.step(np.array([0, 0]))  # STOP ends both episodes
    assert np.array_equal(term0, kept)


def test_sb3_reset_options_are_rejected(point_kw: dict[str, Any]) -> None:
    from gvln.sb3 import GvlnSB3VecEnv

    venv = GvlnSB3VecEnv("point_nav", num_envs=1, **point_kw)
    venv.set_options({"foo": 1})
    with pytest.raises(gvln.ConfigError, match="foo"):
        venv.reset()
    venv.reset()  # the rejected options are not kept


def test_evaluate_errors() -> None:
    with pytest.raises(gvln.ConfigError, match="policy"):
        gvln.evaluate("teleport", episodes=1)
    with pytest.raises(gvln.ConfigError, match="split"):
        gvln.evaluate("random", split="dev", episodes=1)
    # a misspelt keyword is named, with the valid ones (was a bare TypeError from the core)
    with pytest.raises(gvln.ConfigError, match=r"unknown keyword argument\(s\) episode, num_thread; valid: .*episodes"):
        gvln.evaluate("random", episode=1, num_thread=1)


def test_evaluate_keywords_are_the_cores() -> None:
    # gvln.evaluate checks its keywords against a list of its own: it must be the core's
    # signature, less the positional policy and the policy_name its string form sets
    sig = gvln._core.evaluate.__text_signature__
    names = {p.strip().split("=")[0] for p in sig.strip("()").split(",")} - {"*", "policy", "policy_name"}
    assert names == set(gvln._EVALUATE_KWARGS), sig


def test_thread_cap_is_the_cores() -> None:
    assert gvln.envs.MAX_THREADS == gvln._core.MAX_THREADS == 1024
    # the core refuses more itself, for callers of _core that skip the Python checks
    with pytest.raises(gvln.ConfigError, match="num_threads.*at most 1024"):
        gvln._core.evaluate(None, policy_name="random", episodes=1, num_threads=1025)


def test_python_policy_exception_propagates() -> None:
    class Boom(RuntimeError):
        pass

    def policy(obs: dict[str, Any]) -> int:
        raise Boom("from the policy")

    with pytest.raises(Boom, match="from the policy"):
        gvln.evaluate(policy, episodes=1, rig="r2r_ce")


@pytest.mark.parametrize(
    "returned,shown", [("FORWARD", "'FORWARD' (str)"), (None, "None (NoneType)"), (1.0, "1.0 (float)"), (7, "7")]
)
def test_a_policy_returning_a_non_action_is_named(returned: Any, shown: str) -> None:
    def policy(obs: dict[str, Any]) -> Any:
        return returned

    with pytest.raises(gvln.InvalidInputError, match=f"the policy returned {re.escape(shown)}, expected an int action"):
        gvln.evaluate(policy, episodes=1, rig="r2r_ce")


def test_out_of_range_integers_are_config_errors(point_kw: dict[str, Any]) -> None:
    # the core's unsigned ints would otherwise surface as builtin OverflowErrors
    env = gvln.PointNavEnv(**point_kw)
    with pytest.raises(gvln.ConfigError, match=r"seed = 1180591620717411303424 is outside \[0, 2\*\*64\)"):
        env.reset(seed=2**70)
    vec = gvln.PointNavVectorEnv(num_envs=4, **point_kw)
    with pytest.raises(gvln.ConfigError, match=r"seed\[3\] = -4"):
        vec.reset(seed=[1, 2, 3, -4])
    with pytest.raises(gvln.ConfigError, match="num_threads"):
        gvln.PointNavVectorEnv(num_envs=2, num_threads=-1, **point_kw)
    with pytest.raises(gvln.ConfigError, match=r"num_threads must be an int in 0\.\.=1024"):
        gvln.PointNavVectorEnv(num_envs=2, num_threads=100000, **point_kw)
    with pytest.raises(gvln.ConfigError, match="episodes = -1"):
        gvln.evaluate("random", episodes=-1)
    with pytest.raises(gvln.ConfigError, match="group_size = -1"):
        gvln.gear.advantages([1.0, 2.0], -1)
    from gvln.sb3 import GvlnSB3VecEnv

    venv = GvlnSB3VecEnv("point_nav", num_envs=2, **point_kw)
    venv.seed(-1)
    with pytest.raises(gvln.ConfigError, match="seed of env 0"):
        venv.reset()


def test_non_finite_config_values_name_their_field() -> None:
    with pytest.raises(gvln.ConfigError, match=r"nav\.success_distance_m must be finite, found nan"):
        gvln.PointNavEnv(success_distance_m=float("nan"))
    with pytest.raises(gvln.ConfigError, match=r"executor\.cell_m must be finite, found inf"):
        gvln.PixelGoalEnv(executor={"cell_m": float("inf")}, houses=2)
    # checked before the first episode runs, not after it
    with pytest.raises(gvln.ConfigError, match="on_episode must be callable"):
        gvln.evaluate("random", episodes=1, on_episode=5)
