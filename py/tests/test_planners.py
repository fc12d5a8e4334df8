"""The planner bench from Python: a Python planner gets the documented arrays, plugs into the same
bench as the built-ins, and a bad return is a clear error."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import gvln
from gvln.planners import bench

#: One house, two pairs, the small r2r_ce camera, a short budget: quick.
KW: dict[str, Any] = {"houses": 1, "pairs": 2, "seed": 3, "rig": "r2r_ce", "max_steps": 120, "num_threads": 2}


def test_python_planner_gets_the_documented_arrays_and_is_scored_like_the_builtins() -> None:
    calls: list[dict[str, Any]] = []

    def straight(grid: np.ndarray, info: dict[str, Any], start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        calls.append({"grid": grid.copy(), "info": dict(info), "start": start.copy(), "goal": goal.copy()})
        return np.stack([start, goal])

    report = bench({"straight": straight, "astar": "astar"}, **KW)
    names = [p["planner"] for p in report["planners"]]
    assert names == ["straight", "astar"]
    assert len(report["runs"]) == 2 * len(report["cases"]) == 4
    goals = {tuple(np.float32(c["goal_m"])) for c in report["cases"]}
    assert calls, "the planner was called"
    for c in calls:
        g, info = c["grid"], c["info"]
        assert g.dtype == np.uint8 and g.ndim == 2
        assert g.shape == (info["height"], info["width"])
        assert set(np.unique(g)) <= {info["free"], info["unknown"], info["blocked"]} == {0, 1, 2}
        assert info["cell_m"] == pytest.approx(0.05)
        assert c["start"].shape == (2,) and c["start"].dtype == np.float64
        assert tuple(np.float32(c["goal"])) in goals
        # the start lies on the map, in the cell the documented layout gives
        ox, oy = info["origin_m"]
        i = int((c["start"][0] - ox) // info["cell_m"])
        j = int((c["start"][1] - oy) // info["cell_m"])
        assert 0 <= i < info["width"] and 0 <= j < info["height"]
        # the agent stands where it is free of inflation (the bench keeps the start clear)
        assert g[j, i] != info["blocked"]
    for r in report["runs"]:
        assert r["outcome"] in {"success", "no_path", "step_limit", "collision_stuck", "off_goal"}
        assert r["plan_calls"] >= 1
    summary = report["planners"][0]
    assert 0.0 <= summary["success_rate"] <= 1.0
    assert summary["timing"]["calls"] == sum(r["plan_calls"] for r in report["runs"] if r["planner"] == "straight")


def test_no_path_ends_the_run() -> None:
    report = bench({"never": lambda grid, info, start, goal: None}, **KW)
    assert all(r["outcome"] == "no_path" and r["steps"] == 0 for r in report["runs"])
    assert report["planners"][0]["failures"] == {"no_path": len(report["cases"])}


@pytest.mark.parametrize(
    ("ret", "words"),
    [
        (lambda s, g: np.zeros(3), "shape"),
        (lambda s, g: np.zeros((2, 3)), "shape"),
        (lambda s, g: "a path", "not convertible"),
        (lambda s, g: np.array([s, [np.nan, 0.0]]), "non-finite"),
        (lambda s, g: np.array([s, s + 1.0e4]), "outside the map"),
    ],
)
def test_a_bad_return_is_a_clear_error(ret: Any, words: str) -> None:
    def bad(grid: np.ndarray, info: dict[str, Any], start: np.ndarray, goal: np.ndarray) -> Any:
        return ret(start, goal)

    with pytest.raises(gvln.InvalidInputError, match=words) as e:
        bench({"bad": bad}, **{**KW, "pairs": 1})
    assert "bad" in str(e.value)


def test_an_exception_in_the_planner_is_re_raised_and_bad_names_are_config_errors() -> None:
    def boom(grid: np.ndarray, info: dict[str, Any], start: np.ndarray, goal: np.ndarray) -> Any:
        raise KeyError("planner bug")

    with pytest.raises(KeyError, match="planner bug"):
        bench({"boom": boom}, **{**KW, "pairs": 1})
    with pytest.raises(gvln.ConfigError, match="theta_star"):
        bench({"x": "rrt"}, **KW)
    with pytest.raises(gvln.ConfigError, match="callable"):
        bench({"x": 3}, **KW)  # type: ignore[dict-item]
