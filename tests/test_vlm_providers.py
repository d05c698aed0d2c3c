"""The real anthropic and openai SDK clients against a fake server on 127.0.0.1; the
scripted and replay providers; transcripts."""

from __future__ import annotations

import base64
import json

import pytest
from fake_vlm_server import FakeVLMServer, error, malformed, reply

from coast_z3.vlm.base import (
    Image,
    Message,
    ProviderConfigError,
    ProviderError,
    VLMConfig,
    create_provider,
)
from coast_z3.vlm.scripted import ReplayProvider, ScriptedProvider
from coast_z3.vlm.transcript import RecordingProvider, Transcript, read_transcript, show

PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAIAAACQd1PeAAAADElEQVR4nGP4z8AAAAMBAQDJ/pLvAAAAAElFTkSuQmCC")


@pytest.fixture
def server():
    fake = FakeVLMServer()
    yield fake
    fake.close()


def _provider(name, server, sleeps=None, **config):
    settings = {"base_url": server.url if name == "anthropic" else server.url + "/v1",
                "api_key": "test-key", "max_retries": 3, "backoff_s": 0.01} | config
    return create_provider(name, config=VLMConfig(**settings),
                           sleep=(sleeps.append if sleeps is not None else (lambda s: None)))


@pytest.mark.parametrize("stream", [False, True])
def test_anthropic_wire_format_with_image_system_and_turns(server, stream):
    server.outcomes = [reply("the answer")]
    provider = _provider("anthropic", server, stream=stream, model="claude-test",
                         thinking={"type": "enabled", "budget_tokens": 2048}, effort="medium")
    conversation = [Message("user", "first"), Message("assistant", "ok"),
                    Message("user", "look at this")]
    answer = provider.chat(conversation, [Image(PNG)], system="you plan")
    assert answer.text == "the answer" and answer.usage.input_tokens == 11
    assert answer.retries == 0 and answer.stop_reason == "end_turn"
    request = server.requests[0]
    assert request["path"] == "/v1/messages"
    assert request["headers"]["authorization"] == "Bearer test-key"
    assert "anthropic-version" in request["headers"]
    body = request["body"]
    assert body["system"] == "you plan" and body["model"] == "claude-test"
    assert body.get("stream", False) is stream
    assert body["thinking"] == {"type": "enabled", "budget_tokens": 2048}
    assert body["output_config"] == {"effort": "medium"}
    assert [m["role"] for m in body["messages"]] == ["user", "assistant", "user"]
    image, text = body["messages"][-1]["content"]
    assert image["source"] == {"type": "base64", "media_type": "image/png",
                               "data": base64.b64encode(PNG).decode()}
    assert text == {"type": "text", "text": "look at this"}
    assert "temperature" not in body


@pytest.mark.parametrize("stream", [False, True])
def test_openai_wire_format_with_data_url_image(server, stream):
    server.outcomes = [reply("local answer")]
    provider = _provider("openai", server, stream=stream, model="qwen-vl", api_key=None)
    answer = provider.chat([Message("user", "plan this")], [Image(PNG)], system="sys")
    assert answer.text == "local answer"
    request = server.requests[0]
    assert request["path"] == "/v1/chat/completions"
    body = request["body"]
    assert body["model"] == "qwen-vl" and body.get("stream", False) is stream
    assert body["messages"][0] == {"role": "system", "content": "sys"}
    text, image = body["messages"][1]["content"]
    assert text == {"type": "text", "text": "plan this"}
    assert image["image_url"]["url"] == "data:image/png;base64," + base64.b64encode(PNG).decode()
    assert request["headers"]["authorization"].startswith("Bearer ")  # the dummy local key


@pytest.mark.parametrize("name", ["anthropic", "openai"])
def test_429_and_529_are_retried_honouring_retry_after(server, name):
    server.outcomes = [error(429, retry_after=0.25), error(529), reply("finally")]
    sleeps: list[float] = []
    answer = _provider(name, server, sleeps).chat([Message("user", "hi")])
    assert answer.text == "finally" and answer.retries == 2
    assert sleeps[0] == pytest.approx(0.25)  # the server's retry-after
    assert 0 < sleeps[1] <= 0.02  # exponential backoff with jitter from backoff_s
    assert len(server.requests) == 3


@pytest.mark.parametrize("name", ["anthropic", "openai"])
def test_outage_is_reported_after_the_retries(server, name):
    server.outcomes = [error(529)] * 5
    with pytest.raises(ProviderError, match="gave up after 3 retries") as caught:
        _provider(name, server).chat([Message("user", "hi")])
    assert caught.value.status == 529 and caught.value.retries == 3
    assert len(server.requests) == 4


@pytest.mark.parametrize("name", ["anthropic", "openai"])
def test_a_refused_request_is_not_retried(server, name):
    server.outcomes = [error(400)]
    with pytest.raises(ProviderError) as caught:
        _provider(name, server).chat([Message("user", "hi")])
    assert caught.value.status == 400 and len(server.requests) == 1


@pytest.mark.parametrize("stream", [False, True])
@pytest.mark.parametrize("name", ["anthropic", "openai"])
def test_malformed_reply_is_a_provider_error(server, name, stream):
    server.outcomes = [malformed()]
    with pytest.raises(ProviderError):
        _provider(name, server, max_retries=0, stream=stream).chat([Message("user", "hi")])


def test_missing_keys_say_what_to_do(monkeypatch):
    monkeypatch.delenv("ANTHROPIC_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    with pytest.raises(ProviderConfigError, match="ANTHROPIC_API_KEY.*--provider openai"):
        create_provider("anthropic").chat([Message("user", "hi")])
    with pytest.raises(ProviderConfigError, match="--base-url"):
        create_provider("openai").chat([Message("user", "hi")])
    with pytest.raises(ProviderConfigError, match="available: anthropic"):
        create_provider("gemini")


def test_anthropic_base_url_from_the_environment(server, monkeypatch):
    monkeypatch.setenv("ANTHROPIC_API_KEY", "env-key")
    monkeypatch.setenv("ANTHROPIC_BASE_URL", server.url)
    server.outcomes = [reply("via env")]
    assert create_provider("anthropic", config=VLMConfig(stream=False)).chat(
        [Message("user", "hi")]).text == "via env"
    assert server.requests[0]["headers"]["authorization"] == "Bearer env-key"


def test_conversation_must_end_with_a_user_turn():
    with pytest.raises(ValueError, match="ends with a user message"):
        ScriptedProvider(["x"]).chat([Message("user", "a"), Message("assistant", "b")])


def test_transcript_records_and_replay_reproduces(tmp_path, server):
    path = tmp_path / "run.jsonl"
    server.outcomes = [reply("one"), reply("two")]
    with Transcript(path) as transcript:
        recorder = RecordingProvider(_provider("anthropic", server, stream=False), transcript)
        first = recorder.chat([Message("user", "q1")], [Image(PNG)], system="S")
        second = recorder.chat([Message("user", "q1", (Image(PNG),)),
                                Message("assistant", first.text), Message("user", "q2")],
                               system="S")
    records = read_transcript(path)
    assert [r["kind"] for r in records] == ["request", "reply", "request", "reply"]
    assert records[0]["messages"][0]["images"] == [Image(PNG).sha256]
    assert (tmp_path / "run.jsonl.images" / f"{Image(PNG).sha256}.png").read_bytes() == PNG
    assert "test-key" not in path.read_text()  # the key is never written
    replay = ReplayProvider(path)
    assert replay.chat([Message("user", "q1")], [Image(PNG)], system="S").text == "one"
    assert replay.chat([Message("user", "q1", (Image(PNG),)), Message("assistant", "one"),
                        Message("user", "q2")], system="S").text == second.text
    diverged = ReplayProvider(path)
    with pytest.raises(ProviderError, match="diverged.*turn 0.*message 0: text"):
        diverged.chat([Message("user", "another question")], [Image(PNG)], system="S")
    text = show(path)
    assert ">> turn 0" in text and "<< reply to turn 1" in text and "1 image(s)" in text


def test_an_interrupted_transcript_keeps_what_was_received(tmp_path):
    path = tmp_path / "run.jsonl"
    with Transcript(path) as transcript:
        RecordingProvider(ScriptedProvider(["kept"]), transcript).chat([Message("user", "q")])
    with open(path, "a") as handle:
        handle.write('{"kind": "request", "turn": 1, "mess')  # killed mid-write
    records = read_transcript(path)
    assert [r["kind"] for r in records] == ["request", "reply"]
    assert records[1]["text"] == "kept"
    assert json.loads(path.read_text().splitlines()[1])["text"] == "kept"


def test_scripted_replies_can_depend_on_the_conversation():
    provider = ScriptedProvider([lambda messages: f"seen {len(messages)}"])
    assert provider.chat([Message("user", "a")]).text == "seen 1"
    with pytest.raises(ProviderError, match="no reply left"):
        provider.chat([Message("user", "b")])


def test_options_reach_the_sdk_clients():
    from coast_z3.vlm.run import make_provider

    anthropic, config = make_provider("anthropic", api_key="k", timeout_s=7,
                                      thinking_budget=2048, effort="low", max_tokens=900)
    assert anthropic._client.timeout == 7 and anthropic._client.max_retries == 0
    request = anthropic.request([Message("user", "x")], config, "sys")
    assert request["thinking"] == {"type": "enabled", "budget_tokens": 2048}
    assert request["max_tokens"] == 900 and not config.streaming()
    openai, _ = make_provider("openai", base_url="http://127.0.0.1:9/v1", timeout_s=9)
    assert openai._client.timeout == 9
    with pytest.raises(ProviderConfigError, match="at least 1024"):
        make_provider("anthropic", api_key="k", thinking_budget=10)


def test_a_provider_that_gives_up_names_the_server_it_tried():
    from coast_z3.vlm.base import ProviderError, RetryDecision, VLMConfig, with_retries

    def dead():
        raise ConnectionError("connection refused")

    with pytest.raises(ProviderError, match=r"server http://127\.0\.0\.1:9/v1"):
        with_retries(dead, VLMConfig(max_retries=1), lambda exc: RetryDecision(True),
                     sleep=lambda s: None, endpoint="http://127.0.0.1:9/v1")
