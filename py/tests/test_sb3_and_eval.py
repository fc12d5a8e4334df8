"""Stable-Baselines3: check_env, the VecEnv adapter, a PPO smoke run; gvln.evaluate."""

from __future__ import annotations

import json
import subprocess
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.logger import configure

import gvln
from gvln.sb3 import GvlnSB3VecEnv

from conftest import NAV_KW, POINT_KW

REPO = Path(__file__).resolve().parents[2]


def test_sb3_check_env_point_nav_is_clean() -> None:
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        sb3_check_env(gvln.PointNavEnv(**POINT_KW), warn=True)
    assert [str(x.message) for x in w] == []


def test_sb3_check_env_nav() -> None:
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        sb3_check_env(gvln.NavEnv(**NAV_KW), warn=True)
    # the only remark: depth HxWx1 float32 looks like an image to SB3 (it is metres, by design)
    others = [str(x.message) for x in w if "depth" not in str(x.message)]
    assert others == []


def test_sb3_vec_env_same_step_reset() -> None:
    venv = GvlnSB3VecEnv("point_nav", num_envs=2, max_episode_steps=3, **POINT_KW)
    assert venv.get_attr("render_mode") == [None, None]
    assert venv.env_is_wrapped(object) == [False, False]  # type: ignore[arg-type]
    venv.seed(5)
    obs = venv.reset()
    assert obs["goal"].shape == (2, 2)
    first = obs["goal"].copy()
    obs, rew, dones, infos = venv.step(np.array([0, 1]))  # env 0 STOPs, env 1 walks
    assert dones.tolist() == [True, False]
    assert "terminal_observation" in infos[0] and "terminal_observation" not in infos[1]
    assert infos[0]["TimeLimit.truncated"] is False
    assert np.array_equal(infos[0]["terminal_observation"]["goal"], first[0])  # STOP does not move
    # env 0 was reset in the same step: a new episode from the sequence (seed 5, episode 1)
    assert venv.reset_infos[0]["episode_index"] == 1
    obs, rew, dones, infos = venv.step(np.array([1, 1]))
    obs, rew, dones, infos = venv.step(np.array([1, 1]))
    assert dones[1] and infos[1]["TimeLimit.truncated"] is True
    gt = venv.env_method("ground_truth_actions", indices=[0])
    assert len(gt) == 1 and isinstance(gt[0], list) and gt[0][-1] == 0 and all(type(a) is int for a in gt[0])


def test_sb3_vec_env_refuses_bad_actions() -> None:
    venv = GvlnSB3VecEnv("point_nav", num_envs=2, **POINT_KW)
    venv.reset()
    # a cast would turn 0.9 into STOP
    with pytest.raises(gvln.ShapeError, match="dtype float64"):
        venv.step_async(np.array([0.9, 0.9]))
    with pytest.raises(gvln.ShapeError, match=r"shape \(3,\), expected \(2,\)"):
        venv.step_async(np.array([1, 2, 3]))
    # a failed step leaves no actions behind for the next step_wait
    venv.step_async(np.array([1, 9]))
    with pytest.raises(gvln.InvalidInputError):
        venv.step_wait()
    with pytest.raises(gvln.InvalidInputError, match="step_wait without step_async"):
        venv.step_wait()
    obs, rew, dones, infos = venv.step(np.array([1, 1], dtype=np.int32))
    assert rew.shape == (2,) and not dones.any()


def test_ppo_smoke_point_nav(tmp_path: Path) -> None:
    venv = GvlnSB3VecEnv("point_nav", num_envs=4, num_threads=2, **POINT_KW)
    model = PPO("MultiInputPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu", verbose=0)
    # Without a logger of its own, `learn` makes an empty SB3-<time> directory in the system temp dir every run.
    model.set_logger(configure(str(tmp_path / "sb3"), []))
    model.learn(total_timesteps=2048)
    assert model.num_timesteps >= 2048


def _cli() -> Path:
    """The repository's built ``gvln`` binary (release, else debug); skips the test without one."""
    for profile in ("release", "debug"):
        cli = REPO / "target" / profile / "gvln"
        if cli.exists():
            return cli
    pytest.skip("gvln CLI not built")


def test_evaluate_shortest_path_matches_cli(tmp_path: Path) -> None:
    s = gvln.evaluate("shortest-path", episodes=4, rig="r2r_ce", seed=0)
    assert s["SR"] == 1.0 and s["episodes"] == 4
    cli = _cli()
    out = tmp_path / "s.json"
    subprocess.run(
        [str(cli), "eval", "--episodes", "4", "--rig", "r2r_ce", "--quiet", "--json", str(out)],
        check=True,
        capture_output=True,
    )
    ref = json.loads(out.read_text())
    assert set(ref) == set(s)
    for k in ("NE", "SR", "SPL", "nDTW", "TL", "steps"):
        assert s[k] == pytest.approx(ref[k]), k


def test_evaluate_fastdtw_is_the_cli_flag_and_never_above_exact(tmp_path: Path) -> None:
    # FastDTW only ever overestimates the DTW distance, so its nDTW is at most the exact one
    kw: dict[str, Any] = {"episodes": 4, "rig": "r2r_ce", "seed": 3, "return_episodes": True}
    exact, ex = gvln.evaluate("random", **kw)
    fast, fa = gvln.evaluate("random", ndtw="fastdtw", **kw)
    assert all(f["ndtw"] <= e["ndtw"] + 1e-12 for f, e in zip(fa, ex, strict=True))
    assert fast["SR"] == exact["SR"] and fast["TL"] == exact["TL"]
    with pytest.raises(gvln.ConfigError, match="ndtw"):
        gvln.evaluate("random", episodes=1, ndtw="dtw")
    cli = _cli()
    out = tmp_path / "f.json"
    args = ["eval", "--policy", "random", "--episodes", "4", "--rig", "r2r_ce", "--seed", "3"]
    subprocess.run([str(cli), *args, "--fastdtw", "--quiet", "--json", str(out)], check=True, capture_output=True)
    assert fast["nDTW"] == pytest.approx(json.loads(out.read_text())["nDTW"])


def test_evaluate_python_policy() -> None:
    calls: list[dict[str, Any]] = []

    def forward_then_stop(obs: dict[str, Any]) -> int:
        calls.append({"step": obs["step"], "shape": obs["rgb"].shape})
        return 1 if obs["step"] < 3 else 0

    s = gvln.evaluate(forward_then_stop, episodes=2, rig="r2r_ce")
    assert s["episodes"] == 2 and s["steps"] == 4.0
    assert calls and calls[0]["shape"] == (256, 256, 3)
