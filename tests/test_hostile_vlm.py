"""VLM servers that answer something other than their API: the real SDKs against the fake
server with malformed bodies, streamed or not, and replies with lone surrogates. Each is a
ProviderError that says what was wrong, or a reply made safe to send back."""

from __future__ import annotations

import json

import pytest
from fake_vlm_server import FakeVLMServer, Outcome, reply

from coast_z3.cli import main
from coast_z3.vlm.base import Message, ProviderError, Reply, VLMConfig, clean_text, create_provider
from coast_z3.vlm.transcript import RecordingProvider, Transcript, read_transcript


def _event(name: str, data: dict) -> bytes:
    return f"event: {name}\ndata: {json.dumps(data)}\n\n".encode()


_START = {"type": "message_start", "message": {
    "id": "m", "type": "message", "role": "assistant", "model": "x", "content": [],
    "stop_reason": None, "stop_sequence": None, "usage": {"input_tokens": 1, "output_tokens": 0}}}
BODIES = {
    "empty": b"",
    "not-json": b"{this is not json",
    "json-null": b"null",
    "json-list": b"[1, 2]",
    "content-null": b'{"content": null, "choices": null}',
    "content-string": b'{"content": "abc", "choices": "abc"}',
    "choice-without-message": b'{"choices": [1]}',
    "sse-garbage": b"event: message_start\ndata: {not json\n\n",
    "sse-delta-first": _event("content_block_delta", {
        "type": "content_block_delta", "index": 0, "delta": {"type": "text_delta", "text": "x"}}),
    "sse-bad-index": _event("message_start", _START) + _event("content_block_delta", {
        "type": "content_block_delta", "index": 5, "delta": {"type": "text_delta", "text": "x"}}),
    "openai-garbage": b"data: {oops\n\n",
}


@pytest.fixture
def server():
    fake = FakeVLMServer()
    yield fake
    fake.close()


def _provider(name, server, **config):
    url = server.url if name == "anthropic" else server.url + "/v1"
    return create_provider(name, config=VLMConfig(base_url=url, api_key="k", max_retries=0,
                                                  **config), sleep=lambda s: None)


#: the cases the default suite runs (one per failure mode); -m slow runs the whole matrix
QUICK = {("anthropic", True, "sse-delta-first"), ("anthropic", False, "content-null"),
         ("anthropic", True, "sse-bad-index"), ("openai", True, "openai-garbage"),
         ("openai", False, "choice-without-message"), ("openai", True, "empty")}
MATRIX = [pytest.param(name, stream, body, marks=() if (name, stream, body) in QUICK
                       else pytest.mark.slow)
          for name in ("anthropic", "openai") for stream in (False, True)
          for body in sorted(BODIES)]


@pytest.mark.parametrize("name, stream, body", MATRIX)
def test_malformed_bodies_are_provider_errors_that_say_what_was_wrong(server, name, stream,
                                                                       body):
    server.outcomes = [Outcome(raw=BODIES[body])]
    try:
        result = _provider(name, server, stream=stream).chat([Message("user", "hi")])
    except ProviderError as error:
        message = str(error)
        assert message.startswith("the server's"), message  # not "AssertionError: "
        assert not message.endswith(": "), message
        return
    # some bodies are well-formed enough for an SDK (an empty stream with no text): then
    # the reply is a plain empty one, never a half-read object
    assert isinstance(result, Reply) and result.text == ""


@pytest.mark.parametrize("name", ["anthropic", "openai"])
def test_a_lone_surrogate_in_a_reply_is_replaced_before_it_goes_back(server, name, tmp_path):
    server.outcomes = [reply("ab\ud800cd"), reply("second")]
    log = tmp_path / "t.jsonl"
    with Transcript(log) as transcript:
        provider = RecordingProvider(_provider(name, server, stream=False), transcript)
        first = provider.chat([Message("user", "hi")])
        assert first.text == "ab\ufffdcd"
        second = provider.chat([Message("user", "hi"), Message("assistant", first.text),
                                Message("user", "again")])
    assert second.text == "second"  # the next request encoded (it failed, not retried, before)
    sent = json.dumps(server.requests[1]["body"], ensure_ascii=False)
    assert "ab\ufffdcd" in sent
    assert any("ab\ufffdcd" in json.dumps(r, ensure_ascii=False) for r in read_transcript(log))


def test_clean_text_replaces_every_lone_surrogate_and_nothing_else():
    assert clean_text("plain \u00e9 \U0001f600") == "plain \u00e9 \U0001f600"
    assert clean_text("\ud800\udfff\udc00x") == "\ufffd\ufffd\ufffdx"
    assert Message("user", "a\udfffb").text == "a\ufffdb"


def test_a_scripted_reply_with_a_surrogate_writes_a_clean_file(tmp_path, capsys):
    from coast_z3.domains import toy

    analysis = "red is boxed in \ud800"
    good = f"```python\n{toy.REFERENCE_CONSTRAINTS}# \udfff\n```"
    script = tmp_path / "s.json"
    script.write_text(json.dumps([analysis, good]))  # JSON escapes: \ud800 decodes to one
    out = tmp_path / "c.py"
    code = main(["infer", "--provider", "scripted", "--script", str(script), "--out", str(out),
                 "--json"])
    assert code == 0, capsys.readouterr()
    assert out.read_text(encoding="utf-8").endswith("# \ufffd\n")


@pytest.mark.parametrize("content", [b"\xff\xfe[]", b"[" * 100_000 + b"]" * 100_000])
def test_a_broken_script_file_is_bad_input(tmp_path, capsys, content):
    script = tmp_path / "s.json"
    script.write_bytes(content)
    code = main(["infer", "--provider", "scripted", "--script", str(script),
                 "--out", str(tmp_path / "c.py")])
    assert code == 2
    assert "s.json" in capsys.readouterr().err


def test_a_malformed_stream_through_infer_is_one_line_that_says_why(server, tmp_path, capsys,
                                                                   monkeypatch):
    monkeypatch.setenv("ANTHROPIC_API_KEY", "test-key")
    server.outcomes = [Outcome(raw=BODIES["sse-delta-first"])]
    code = main(["infer", "--provider", "anthropic", "--base-url", server.url, "--out",
                 str(tmp_path / "c.py"), "--max-tokens", "9000"])
    out = capsys.readouterr().out.strip()
    assert code == 1 and len(out.splitlines()) == 1
    assert "VLM call failed: the server's reply is not a readable Anthropic messages reply: " \
           "the stream ended before a complete message" in out


@pytest.mark.parametrize("records", [
    ["[1, 2]", '"text"', '{"kind": "request"}'],
    ['{"kind": "request", "turn": 1, "messages": [5]}'],
    ['{"kind": "request", "turn": 1, "messages": [{"role": "user", "text": "hi", "images": []}]}',
     '{"kind": "reply", "turn": 1, "text": 7, "usage": "many"}'],
], ids=["not-records", "message-not-a-record", "reply-without-text"])
def test_a_hostile_replay_transcript_is_a_provider_error(tmp_path, records):
    from coast_z3.vlm.scripted import ReplayProvider

    path = tmp_path / "t.jsonl"
    path.write_text("\n".join(records) + "\n")
    with pytest.raises(ProviderError):
        ReplayProvider(path).chat([Message("user", "hi")])


def test_a_replay_reply_with_odd_fields_still_replays(tmp_path):
    from coast_z3.vlm.scripted import ReplayProvider

    path = tmp_path / "t.jsonl"
    path.write_text(
        '{"kind": "request", "turn": 1, "messages": [{"role": "user", "text": "hi", '
        '"images": []}]}\n{"kind": "reply", "turn": 1, "text": "ok\\ud800", "usage": [], '
        '"latency_s": "slow", "retries": -3, "model": 5}\n')
    reply = ReplayProvider(path).chat([Message("user", "hi")])
    assert (reply.text, reply.retries, reply.model, reply.latency_s) == ("ok\ufffd", 0, "", 0.0)
