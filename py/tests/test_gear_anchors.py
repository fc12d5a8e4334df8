"""gvln/GearAnchors-v0 and gvln.gear.GearAnchors: prompts, step shapes, advantages against
hand-worked values, GEAR-set round trip."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest

import gvln
import gvln.gear
from gvln import _core

KW: dict[str, Any] = {"houses": 2, "episodes_per_house": 2, "vocab_houses": 2}


@pytest.fixture(scope="module")
def live() -> _core.GearAnchorSet:
    # 4 anchors along the pixel oracle's path from two envs
    from gvln.envs import decision_config_json

    return _core.GearAnchorSet.from_live(decision_config_json("grounded", KW), 4, 2, 5, 2)


def hand_advantages(r: list[float], valid: list[bool], correct: list[bool]) -> list[float]:
    """The appendix formula worked out in plain Python: population std, eps 0.05, tau 0.02, w_wrong 0.4."""
    m = sum(r) / len(r)
    sd = (sum((x - m) ** 2 for x in r) / len(r)) ** 0.5
    if not any(valid) or sd < 0.02:
        w = 0.0
    elif not any(correct):
        w = 0.4
    else:
        w = 1.0
    return [w * (x - m) / max(sd, 0.05) for x in r]


def test_plain_class_prompts_and_step(live: _core.GearAnchorSet) -> None:
    ga = gvln.gear.GearAnchors(2, anchors=live)
    prompts = ga.reset()
    assert [p["anchor_index"] for p in prompts] == [0, 1]
    p = prompts[0]
    assert p["anchor_id"] == live.ids[0]
    assert p["images"][0].shape == (256, 960, 3) and p["images"][0].dtype == np.uint8
    roles = [m["role"] for m in p["messages"]]
    assert roles[0] == "system" and roles[-1] == "user"
    assert {"type": "image"} in p["messages"][-1]["content"]  # placeholder, image given as an array
    gold = [live.gold_text(i) for i in range(2)]
    completions = [[gold[0], "nonsense", gold[0]], ["<think>x</think>", "y", "z"]]
    rewards, breakdowns, adv = ga.step(completions)
    assert rewards.shape == (2, 3) and adv.shape == (2, 3) and len(breakdowns) == 2 and len(breakdowns[0]) == 3
    assert breakdowns[0][1]["invalid_reason"]["code"] == "missing_think"
    assert list(rewards[1]) == [-1.0, -1.0, -1.0]
    # the same numbers from the direct score call
    for i, group in enumerate(completions):
        for k, text in enumerate(group):
            assert rewards[i, k] == live.score(i, text)["total"]
    # advantages: the appendix formula, worked in plain Python
    for i in range(2):
        r = list(rewards[i])
        v = [not b["invalid"] for b in breakdowns[i]]
        c = [bool(b["decision_correct"]) for b in breakdowns[i]]
        assert np.allclose(adv[i], hand_advantages(r, v, c), atol=1e-12)
    assert adv[1].tolist() == [0.0, 0.0, 0.0], "an all-invalid group has no advantage"
    # {gold, garbage, gold}: mean = (2r - 1)/3, std = sqrt(2) (r + 1)/3 -> A = (1/sqrt 2, -sqrt 2, 1/sqrt 2)
    assert np.allclose(adv[0], [2**-0.5, -(2**0.5), 2**-0.5], atol=1e-9)
    assert [p["anchor_index"] for p in ga.prompts()] == [2, 3], "step moves to the next anchors"


def test_prompts_carry_the_earlier_views_as_context_images(live: _core.GearAnchorSet, tmp_path: Path) -> None:
    # ids end in ".d{k}": decision k of an episode shows the min(k, 3) earlier views (the last one
    # the previous anchor's own), then its own; a first decision has no context
    ga = gvln.gear.GearAnchors(1, anchors=live, image_urls=True)
    seen = 0
    for i, aid in enumerate(live.ids):
        k = int(aid.rsplit(".d", 1)[1])
        p = ga._prompt(i)
        assert len(p["images"]) == min(k, 3) + 1 and live.context_images(i).shape == (min(k, 3), 256, 960, 3)
        assert np.array_equal(p["images"][-1], live.image(i))
        urls = [c for m in p["messages"] if isinstance(m["content"], list) for c in m["content"]]
        assert sum(c["type"] == "image_url" for c in urls) == len(p["images"]), "one image part per image"
        # (compared where the set holds decision k - 1 too: states GEAR does not retain are skipped)
        if k > 0 and i > 0 and live.ids[i - 1] == f"{aid.rsplit('.d', 1)[0]}.d{k - 1}":
            assert np.array_equal(p["images"][-2], live.image(i - 1))
            seen += 1
    assert seen > 0, "some anchor has context"
    # kept through a GEAR-set round trip
    live.save(str(tmp_path / "g"))
    disk = gvln.gear.open_set(tmp_path / "g")
    for i in range(len(live)):
        assert np.array_equal(disk.context_images(i), live.context_images(i))
        assert json.loads(disk.prompt_json(i)) == json.loads(live.prompt_json(i))


def test_make_vec_gear_anchors(live: _core.GearAnchorSet) -> None:
    venv = gymnasium.make_vec("gvln/GearAnchors-v0", num_envs=2, anchors=live)
    obs, infos = venv.reset(seed=3)
    assert venv.observation_space.contains(obs)
    assert obs["image"].shape == (2, 256, 960, 3) and len(infos["prompt"]) == 2
    idx = obs["anchor_index"].tolist()
    assert sorted(idx) != [] and infos["anchor_id"] == [live.ids[i] for i in idx]
    g = 4
    obs2, rewards, term, trunc, infos = venv.step([[live.gold_text(i)] * g for i in idx])
    assert rewards.shape == (2, g) and term.all() and not trunc.any()
    assert infos["advantages"].shape == (2, g)
    assert np.all(infos["advantages"] == 0.0), "identical outputs: sigma 0 < tau_var"
    venv.close()


def test_advantages_function_matches_the_formula() -> None:
    r = np.array([[0.9, -1.0, 0.3, 0.3], [0.2, 0.21, 0.2, 0.2], [0.5, -0.5, 0.1, 0.0]])
    valid = np.array([[True, False, True, True], [True] * 4, [True] * 4])
    correct = np.array([[True, False, False, False], [True] * 4, [False] * 4])
    a = gvln.gear.advantages(r, 4, valid=valid, correct=correct)
    assert a.shape == (3, 4)
    for i in range(3):
        assert np.allclose(a[i], hand_advantages(list(r[i]), list(valid[i]), list(correct[i])), atol=1e-12)
    assert np.all(a[1] == 0.0)  # std 0.0043 < tau_var
    assert np.allclose(a[2], 0.4 * (r[2] - r[2].mean()) / r[2].std())  # no correct decision: w_wrong
    with pytest.raises(gvln.InvalidInputError, match="whole number of groups"):
        gvln.gear.advantages(np.zeros(5), 4)
    with pytest.raises(gvln.ConfigError):
        gvln.gear.advantages(np.zeros(4), 4, eps_a=-1.0)


def test_gear_set_round_trip_scores_identically(live: _core.GearAnchorSet, tmp_path: Path) -> None:
    d = tmp_path / "gear"
    assert live.save(str(d)) == len(live)
    manifest = json.loads((d / "manifest.json").read_text())
    assert manifest["anchors"] == len(live)
    disk = gvln.gear.open_set(d)
    assert disk.ids == live.ids
    texts = [live.gold_text(0) or "", "nonsense", live.gold_text(1) or ""]
    for i in range(len(live)):
        for t in texts:
            assert disk.score(i, t) == live.score(i, t)
    ga = gvln.gear.GearAnchors(2, gear_set_dir=d)
    assert ga.reset()[0]["messages"][0]["role"] == "system"


def write_png(path: Path, rgb: np.ndarray) -> None:
    """An 8-bit RGB PNG written with the standard library only (filter 0 on every row)."""
    import struct
    import zlib

    h, w, _ = rgb.shape

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    )


def test_export_prompts_show_the_exported_current_image(live: _core.GearAnchorSet, tmp_path: Path) -> None:
    # A data-engine export: gear/ beside gear_prompts.jsonl, whose rows list the prompt's image files
    # (context first, the current visual-memory image last). GearAnchors must show that image, not rgb.npy.
    root = tmp_path / "export"
    live.save(str(root / "gear"))
    h, w = live.image(0).shape[:2]
    memory = np.random.default_rng(0).integers(0, 256, size=(h, w, 3), dtype=np.uint8)
    write_png(root / "memory.png", memory)
    assert np.array_equal(_core.read_png(str(root / "memory.png")), memory)
    row = {
        "anchor_id": live.ids[0],
        "prompt": [{"role": "user", "content": [{"type": "image"}]}],
        "images": ["memory.png"],
    }
    (root / "gear_prompts.jsonl").write_text(json.dumps(row) + "\n")
    ga = gvln.gear.GearAnchors(1, gear_set_dir=root / "gear")
    shown = ga.reset()[0]["images"][-1]
    assert np.array_equal(shown, memory) and not np.array_equal(shown, live.image(0))
    # image_urls: the row's image part becomes that PNG file, byte for byte, as a data URL
    import base64

    urls = gvln.gear.GearAnchors(1, gear_set_dir=root / "gear", image_urls=True).reset()[0]["messages"]
    part = urls[0]["content"][0]
    assert part["type"] == "image_url", part
    prefix = "data:image/png;base64,"
    assert part["image_url"]["url"].startswith(prefix)
    assert base64.b64decode(part["image_url"]["url"][len(prefix) :]) == (root / "memory.png").read_bytes()
    # a row whose image parts and files disagree is refused, not paired up wrongly
    row["images"] = ["memory.png", "memory.png"]
    (root / "gear_prompts.jsonl").write_text(json.dumps(row) + "\n")
    with pytest.raises(gvln.InvalidInputError, match="1 image parts but its row lists 2"):
        gvln.gear.GearAnchors(1, gear_set_dir=root / "gear", image_urls=True).reset()
    with pytest.raises(gvln.GvlnError, match="missing.png"):
        _core.read_png(str(root / "missing.png"))


def test_errors_name_the_problem(live: _core.GearAnchorSet, tmp_path: Path) -> None:
    with pytest.raises(gvln.ShapeError, match="is a str"):
        gvln.gear.GearAnchors(2, anchors=live).step(["ab", "cd"])
    with pytest.raises(gvln.ShapeError, match="groups of 3"):
        gvln.gear.advantages(np.zeros((2, 3)), 2)
    with pytest.raises(gvln.InvalidInputError, match="no anchor with id"):
        live.score("nope", "x")
    with pytest.raises(gvln.InvalidInputError, match="out of range"):
        live.score(99, "x")
    with pytest.raises(gvln.InvalidInputError, match="same G"):
        live.score_groups([0, 1], [["a", "b"], ["c"]])
    with pytest.raises(gvln.ShapeError):
        gvln.gear.GearAnchors(2, anchors=live).step([["a"]])
    with pytest.raises(gvln.ConfigError, match="exactly one"):
        gvln.gear.GearAnchors(2)
    # env config only means something for live anchors; elsewhere it would be dropped silently
    with pytest.raises(gvln.ConfigError, match=r"\['bogus'\] configure the envs of live_anchors"):
        gvln.gear.GearAnchors(2, anchors=live, bogus=1)
    # one completion per anchor has no group: its advantage would be 0 whatever it scored
    with pytest.raises(gvln.InvalidInputError, match="at least 2 completions"):
        gvln.gear.GearAnchors(2, anchors=live).step([["a"], ["b"]])
    with pytest.raises(gvln.GvlnError):
        _core.GearAnchorSet.open(str(tmp_path / "missing"))


def test_callers_cannot_change_the_cached_prompts(live: _core.GearAnchorSet) -> None:
    # a GRPO loop appends the model's reply to the prompt messages; the next batch must not see it
    ga = gvln.gear.GearAnchors(1, anchors=live)
    first = ga.reset()[0]
    n = len(first["messages"])
    first["messages"].append({"role": "assistant", "content": "x"})
    first["messages"][0]["content"] = "changed"
    again = ga.reset()[0]
    assert len(again["messages"]) == n and again["messages"][0]["content"] != "changed"
    # the images are shared, so they are read-only rather than copied on every call
    with pytest.raises(ValueError, match="read-only"):
        again["images"][-1][:] = 0
    assert np.array_equal(ga.reset()[0]["images"][-1], live.image(again["anchor_index"]))
