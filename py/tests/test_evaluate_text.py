"""gvln.evaluate with text and structured decision policies from Python, episode shards, streaming.

The independent truth is the Rust evaluator running the built-in pixel oracle: a Python callable
that replays the oracle's recorded text must give the same summary and records, bit for bit.
"""

from __future__ import annotations

import base64
import http.server
import json
import re
import struct
import threading
from collections.abc import Iterator
from typing import Any

import pytest

import gvln
from gvln import _core

EP = 4
KW: dict[str, Any] = {"episodes": EP, "seed": 3}
#: Keys whose values depend on the wall clock or the policy's name, not on the evaluation.
VOLATILE = {"seconds", "policy"}


@pytest.fixture(scope="module")
def oracle() -> tuple[dict[str, Any], list[dict[str, Any]], dict[str, list[str]]]:
    summary, records = gvln.evaluate("pixel-oracle", return_episodes=True, **KW)
    replies = _core.pixel_oracle_replies(**KW)
    return summary, records, replies


def same_summary(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert set(a) == set(b)
    for k in set(a) - VOLATILE:
        assert a[k] == b[k], k


def test_replayed_oracle_text_reproduces_the_builtin_exactly(oracle: Any) -> None:
    summary, records, replies = oracle
    assert summary["invalid_decisions"] == 0.0 and summary["SR"] > 0.5
    assert sum(len(v) for v in replies.values()) == round(summary["decisions"] * EP)

    def replay(d: dict[str, Any]) -> str:
        return replies[d["episode_id"]][d["decision_index"]]

    s, recs = gvln.evaluate(replay, policy_kind="decision", return_episodes=True, **KW)
    same_summary(s, summary)
    assert s["policy"] == "replay"
    assert recs == records  # positions, metrics, grounding diagnostics: every bit


def test_the_callable_sees_the_http_prompt(oracle: Any) -> None:
    _, _, replies = oracle
    seen: list[dict[str, Any]] = []

    def look(d: dict[str, Any]) -> str:
        seen.append(d)
        return replies[d["episode_id"]][d["decision_index"]]

    gvln.evaluate(look, policy_kind="decision", num_threads=1, **KW)
    first = [d for d in seen if d["decision_index"] == 0]
    later = [d for d in seen if d["decision_index"] == 2]
    assert len(first) == EP and later
    for d in seen:
        h, w, c = d["rgb"].shape
        assert c == 3 and d["rgb"].dtype.name == "uint8"
        msgs = d["messages"]
        assert msgs[0]["role"] == "system" and "<think>" in msgs[0]["content"]
        assert d["instruction"] in msgs[1]["content"][0]["text"]
        # the last image part is the current view: a PNG of the rgb's size (IHDR read by hand)
        last = msgs[-1]["content"]
        url = [p for p in last if p["type"] == "image_url"][-1]["image_url"]["url"]
        png = base64.b64decode(url.removeprefix("data:image/png;base64,"))
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        assert struct.unpack(">II", png[16:24]) == (w, h)
        images = sum(p["type"] == "image_url" for m in msgs if isinstance(m["content"], list) for p in m["content"])
        # the current view plus up to three earlier ones, one per earlier decision
        assert images == 1 + min(d["decision_index"], 3)
        # history: the <think> of earlier decisions, also sent as assistant turns
        assert len(d["history"]) == min(d["decision_index"], 3)
        assistant = [m["content"] for m in msgs if m["role"] == "assistant"]
        assert assistant == d["history"]
    for d in first:
        assert [m["role"] for m in d["messages"]] == ["system", "user"] and d["history"] == []
    for d in later:
        think = re.search(r"<think>(.*)</think>", replies[d["episode_id"]][1], re.S)
        assert think is not None and d["history"][-1] == think.group(1)


def test_malformed_text_is_an_invalid_decision(oracle: Any) -> None:
    summary, records, replies = oracle

    # garbage first, then the oracle's text: the garbage idles one step, the rest replays
    def garbage_first(d: dict[str, Any]) -> str:
        if d["decision_index"] == 0:
            return "MOVE to the sofa, please"
        return replies[d["episode_id"]][d["decision_index"] - 1]

    s, recs = gvln.evaluate(garbage_first, policy_kind="decision", return_episodes=True, **KW)
    assert s["invalid_decisions"] == 1.0
    assert s["decisions"] == summary["decisions"] + 1 and s["steps"] == summary["steps"] + 1
    assert s["SR"] == summary["SR"] and s["NE"] == summary["NE"]
    for r, o in zip(recs, records, strict=True):
        assert r["invalid_decisions"] == 1
        assert r["positions_m"] == [o["positions_m"][0], *o["positions_m"]]

    # never valid: every decision idles until the 500-step budget ends the episode as a failure
    s = gvln.evaluate(lambda d: "no idea", policy_kind="decision", with_messages=False, episodes=1)
    assert (s["steps"], s["decisions"], s["invalid_decisions"], s["SR"]) == (500.0, 500.0, 500.0, 0.0)


def structured(text: str) -> dict[str, Any]:
    """The oracle's JSON action as the structured dict form."""
    j = json.loads(text[text.index("</think>") + len("</think>") :])
    d: dict[str, Any] = {"kind": j["action"], "subtask": j["subtask"]}
    if "direction" in j:
        d["direction"] = j["direction"]
    if "target" in j:
        d["point"], d["label"] = j["target"]["point"], j["target"]["label"]
    return d


def test_structured_dicts_drive_the_executor_like_text(oracle: Any) -> None:
    summary, records, replies = oracle

    def as_dict(d: dict[str, Any]) -> dict[str, Any]:
        return structured(replies[d["episode_id"]][d["decision_index"]])

    s, recs = gvln.evaluate(as_dict, policy_kind="decision", with_messages=False, return_episodes=True, **KW)
    # same decisions, same executor: the same trajectories (the diagnostics differ: no groundings)
    assert [r["positions_m"] for r in recs] == [r["positions_m"] for r in records]
    for k in ("NE", "OS", "SR", "SPL", "nDTW", "SDTW", "TL", "steps", "decisions", "invalid_decisions"):
        assert s[k] == summary[k], k


@pytest.mark.parametrize(
    ("reply", "needle"),
    [
        ({"kind": "JUMP"}, "MOVE, TURN or STOP"),
        ({"kind": "MOVE"}, 'needs "point"'),
        ({"kind": "MOVE", "point": [500, 1001]}, "outside"),
        ({"kind": "MOVE", "point": [1, 2, 3]}, "2 integers"),
        ({"kind": "TURN", "direction": "up"}, "left, right or around"),
        ({"kind": "STOP", "point": [1, 2]}, "takes no"),
        ({"kind": "STOP", "speed": 3}, 'unknown key "speed"'),
        (42, "returned int"),
    ],
)
def test_bad_structured_replies_raise(reply: Any, needle: str) -> None:
    with pytest.raises(gvln.InvalidInputError, match=re.escape(needle)):
        gvln.evaluate(lambda d: reply, policy_kind="decision", with_messages=False, episodes=1)


def test_exceptions_propagate_as_raised() -> None:
    class Boom(RuntimeError):
        pass

    boom = Boom("the VLM fell over")
    calls = []

    def policy(d: dict[str, Any]) -> str:
        calls.append(1)
        raise boom

    with pytest.raises(Boom) as info:
        gvln.evaluate(policy, policy_kind="decision", with_messages=False, episodes=6, num_threads=1)
    assert info.value is boom
    assert len(calls) == 1  # the other episodes fail fast instead of calling Python again

    with pytest.raises(Boom):
        gvln.evaluate("pixel-oracle", episodes=1, on_episode=lambda r: policy({}))


def test_shards_by_id_and_streaming_merge_to_the_same_summary(oracle: Any) -> None:
    summary, records, _ = oracle
    ids = [r["episode_id"] for r in records]
    assert ids == _core.episode_ids(**KW)
    shards = [ids[1::2], ids[0::2]]  # interleaved: shards split houses
    got: dict[str, dict[str, Any]] = {}
    for shard in shards:
        s, recs = gvln.evaluate("pixel-oracle", episode_ids=shard, return_episodes=True, **KW)
        assert [r["episode_id"] for r in recs] == shard and s["episodes"] == len(shard)
        got.update({r["episode_id"]: r for r in recs})
    merged = [got[i] for i in ids]
    assert merged == records
    same_summary(_core.summarize(merged, policy="pixel-oracle"), summary)

    streamed: list[dict[str, Any]] = []
    s, recs = gvln.evaluate("pixel-oracle", on_episode=streamed.append, return_episodes=True, **KW)
    assert recs == records and sorted(streamed, key=lambda r: ids.index(r["episode_id"])) == records
    same_summary(s, summary)


def test_bad_selection_and_specs_are_config_errors() -> None:
    with pytest.raises(gvln.ConfigError, match="not among the 4 generated"):
        gvln.evaluate("forward", episode_ids=["99"], **KW)
    with pytest.raises(gvln.ConfigError, match="given twice"):
        gvln.evaluate("forward", episode_ids=["1", "1"], **KW)
    with pytest.raises(gvln.ConfigError, match="is empty"):
        gvln.evaluate("forward", episode_ids=[], **KW)
    with pytest.raises(gvln.ConfigError, match="pixel-oracle"):
        gvln.evaluate("pixel-orakel", **KW)
    with pytest.raises(gvln.ConfigError, match="policy_kind"):
        gvln.evaluate(lambda d: 0, policy_kind="macro", **KW)
    with pytest.raises(gvln.ConfigError, match="without TLS"):
        gvln.evaluate({"http": {"base_url": "https://x", "model": "m"}}, **KW)
    with pytest.raises(gvln.ConfigError, match="unknown field"):
        gvln.evaluate({"http": {"base_url": "http://x", "model": "m", "tempo": 1}}, **KW)
    with pytest.raises(gvln.ConfigError, match="spec or a callable"):
        gvln.evaluate({"grpc": {}}, **KW)
    with pytest.raises(gvln.InvalidInputError, match="episode records"):
        _core.summarize([{"episode_id": "0"}])


@pytest.fixture
def stop_server() -> Iterator[tuple[str, list[dict[str, Any]]]]:
    """An OpenAI-compatible server that answers every request with a valid STOP."""
    bodies: list[dict[str, Any]] = []
    stop = '<think>I have not moved yet. I am done.</think>\n{"subtask": "stop", "action": "STOP"}'

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_POST(self) -> None:  # noqa: N802 (http.server's naming)
            bodies.append(json.loads(self.rfile.read(int(self.headers["Content-Length"]))))
            out = json.dumps({"choices": [{"message": {"role": "assistant", "content": stop}}]}).encode()
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(out)))
            self.end_headers()
            self.wfile.write(out)

        def log_message(self, *args: Any) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}", bodies
    server.shutdown()


def test_http_spec_runs_the_served_model(stop_server: tuple[str, list[dict[str, Any]]]) -> None:
    url, bodies = stop_server
    s = gvln.evaluate({"http": {"base_url": url, "model": "qwen-test", "retries": 0}}, episodes=2)
    assert s["policy"] == "http:qwen-test"
    assert (s["decisions"], s["steps"], s["invalid_decisions"]) == (1.0, 1.0, 0.0)
    assert len(bodies) == 2 and all(b["model"] == "qwen-test" for b in bodies)
    assert bodies[0]["messages"][0]["role"] == "system"

    # a Python callable is shown exactly the messages the HTTP policy sends
    bodies.clear()
    spec = {"http": {"base_url": url, "model": "qwen-test", "retries": 0}}
    gvln.evaluate(spec, episodes=2, num_threads=1)
    shown: list[Any] = []

    def stop(d: dict[str, Any]) -> str:
        shown.append(d["messages"])
        return '<think>I have not moved yet. I am done.</think>\n{"subtask": "stop", "action": "STOP"}'

    gvln.evaluate(stop, policy_kind="decision", episodes=2, num_threads=1)
    assert shown == [b["messages"] for b in bodies]
