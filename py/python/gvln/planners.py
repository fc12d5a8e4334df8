"""The planner test bench of ``gvln planners`` from Python: built-in planners and planners written
in Python, on generated houses with the real physics and depth sensing.

A Python planner is a callable ``fn(grid, info, start, goal)`` returning ``None`` (no path) or an
``[N, 2]`` array of world points (metres) from the start to the goal:

* ``grid``: ``uint8`` array ``[H, W]``, the agent's map so far with obstacles inflated by the agent
  radius plus a margin. ``grid[j, i]`` is the cell whose centre is
  ``origin_m + ((i + 0.5) * cell_m, (j + 0.5) * cell_m)``: row ``j`` runs along world +x, row 0
  is the lowest y (not an image: flip it to show it). Values ``0`` free, ``1`` unknown (passable,
  ``unknown_cost`` times dearer for the built-ins), ``2`` blocked.
* ``info``: ``cell_m``, ``origin_m`` (x, y of cell (0, 0)'s minimum corner), ``width``, ``height``,
  ``free``, ``unknown``, ``blocked`` (the three codes), ``unknown_cost``, ``start_yaw_rad``.
* ``start``, ``goal``: ``float64`` arrays ``[2]``, world metres.

The bench calls it at the start, whenever new depth blocks a segment of its last path, after a
collision, and when its path is used up short of the goal. A return that is not ``None`` or an
``[N, 2]`` array, or has a NaN or a point off the map, raises :class:`gvln.InvalidInputError`;
an exception inside the callable is re-raised as is.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from typing import Any

from gvln import _core

#: Names of the built-in planners.
BUILTIN = ("astar", "theta_star", "dstar_lite", "oracle")


def bench(
    planners: Mapping[str, str | Callable[..., Any]] | None = None,
    *,
    houses: int = 2,
    pairs: int = 3,
    seed: int = 0,
    **kwargs: Any,
) -> dict[str, Any]:
    """Run the planner bench and return the report dict of ``gvln planners --json``.

    ``planners`` maps a name (used in the report) to a built-in planner's name (``"astar"``,
    ``"theta_star"``, ``"dstar_lite"``, ``"oracle"``) or a Python planner callable (module docs);
    default: every built-in. ``houses`` x ``pairs`` seeded start/goal pairs from ``seed``. Other
    keyword arguments: ``split`` ("val_unseen"), ``task`` ("r2r_ce"), ``rig`` ("groundingvln"),
    ``depth_noise`` ("none" or "d435"), ``pose`` ("gt" or "noisy_odometry"), ``max_steps`` (500),
    ``num_threads`` (0 = all cores).

    The report has ``config``, ``cases`` (start, goal, geodesic, doors, difficulty), ``planners``
    (one summary per planner: ``success_rate``, ``success_by_difficulty``, ``path_ratio_mean``,
    ``collisions_mean``, ``replans_mean``, ``failures``, ``timing`` with ``median_ms`` / ``p95_ms``)
    and ``runs`` (one record per planner and case).
    """
    chosen: dict[str, str | Callable[..., Any]] = (
        dict(planners) if planners is not None else {name: name for name in BUILTIN}
    )
    return json.loads(_core.bench_planners(chosen, houses=houses, pairs=pairs, seed=seed, **kwargs))


__all__ = ["BUILTIN", "bench"]
