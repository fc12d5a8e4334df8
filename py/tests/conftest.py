"""Shared settings: small, fast env configs (few houses, cached)."""

from __future__ import annotations

from typing import Any

import pytest

#: Nav with the single 256x256 r2r_ce camera and two houses: quick to build and render.
NAV_KW: dict[str, Any] = {"rig": "r2r_ce", "houses": 2, "episodes_per_house": 2, "vocab_houses": 2}
#: PointNav with 64x64 depth.
POINT_KW: dict[str, Any] = {"houses": 2, "episodes_per_house": 2, "depth_width_px": 64, "depth_height_px": 64}


@pytest.fixture
def nav_kw() -> dict[str, Any]:
    return dict(NAV_KW)


@pytest.fixture
def point_kw() -> dict[str, Any]:
    return dict(POINT_KW)
