"""Offline providers: ``scripted`` answers from a list, ``replay`` from a recorded transcript.

``scripted`` is for testing the loop logic: each reply is a string or a function of the
conversation (so a test can answer according to what it was sent), and every call is kept in
``calls``. ``replay`` re-runs a past run offline: it checks that each request is the one that
was recorded (same system prompt, texts and image hashes) and returns the recorded reply, so
the planner receives byte for byte what it received then; a run that diverges is an error,
not a silent mismatch.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

from .base import (
    Image,
    Message,
    ProviderError,
    Reply,
    Usage,
    VLMConfig,
    count_of,
    text_of,
    with_images,
)
from .transcript import message_record, read_transcript

ScriptItem = str | Callable[[list[Message]], str]


class ScriptedProvider:
    name = "scripted"
    default_model = "scripted"

    def __init__(self, replies: Sequence[ScriptItem] = (), config: VLMConfig | None = None
                 ) -> None:
        self.replies = list(replies)
        self.config = config
        self.calls: list[tuple[str, list[Message]]] = []

    def chat(self, messages: Sequence[Message], images: Sequence[Image] = (),
             config: VLMConfig | None = None, *, system: str = "") -> Reply:
        messages = with_images(messages, images)
        self.calls.append((system, messages))
        if not self.replies:
            raise ProviderError(f"the scripted provider has no reply left for call "
                                f"{len(self.calls)}")
        item = self.replies.pop(0)
        text = item(messages) if callable(item) else item
        return Reply(text, Usage(sum(len(m.text) for m in messages) // 4, len(text) // 4),
                     0.0, "scripted")


class ReplayProvider:
    name = "replay"
    default_model = "replay"

    def __init__(self, transcript: str | os.PathLike | None = None,
                 config: VLMConfig | None = None, strict: bool = True) -> None:
        if transcript is None:
            raise ProviderError("the replay provider needs a transcript file (--transcript)")
        self.path = os.fspath(transcript)
        # a transcript is a file like any other: records of the wrong shape are skipped
        # (requests) or refused when their turn comes (replies), never a traceback
        records = [r for r in read_transcript(transcript) if isinstance(r, dict)]
        self.requests = [r for r in records if r.get("kind") == "request"
                         and isinstance(r.get("messages"), list)]
        self.replies = {r.get("turn"): r for r in records if r.get("kind") == "reply"}
        self.strict = strict
        self.config = config
        self.position = 0

    def chat(self, messages: Sequence[Message], images: Sequence[Image] = (),
             config: VLMConfig | None = None, *, system: str = "") -> Reply:
        messages = with_images(messages, images)
        if self.position >= len(self.requests):
            raise ProviderError(f"the replayed run {self.path} has only "
                                f"{len(self.requests)} request(s); this run asks for more")
        recorded = self.requests[self.position]
        self.position += 1
        turn = recorded.get("turn")
        sent = [message_record(m) for m in messages]
        if self.strict and (recorded.get("system", "") != system
                            or recorded["messages"] != sent):
            where = _difference(recorded, system, sent)
            raise ProviderError(f"the run diverged from {self.path} at turn {turn}: the "
                                f"request differs from the recorded one ({where})")
        reply = self.replies.get(turn)
        if reply is None:
            raise ProviderError(f"turn {turn} of {self.path} has no recorded reply (the "
                                "recorded run failed or was interrupted there)")
        usage = reply.get("usage")
        usage = usage if isinstance(usage, dict) else {}
        latency = reply.get("latency_s", 0.0)
        if not isinstance(reply.get("text"), str):
            raise ProviderError(f"turn {turn} of {self.path}: the recorded reply has no text")
        return Reply(reply["text"], Usage(count_of(usage.get("input_tokens", 0)),
                                          count_of(usage.get("output_tokens", 0))),
                     float(latency) if isinstance(latency, (int, float)) else 0.0,
                     text_of(reply.get("model", "")), count_of(reply.get("retries", 0)),
                     text_of(reply.get("stop_reason", "")))


def _difference(recorded: dict, system: str, sent: list[dict]) -> str:
    if recorded.get("system", "") != system:
        return "system prompt"
    if len(recorded["messages"]) != len(sent):
        return f"{len(sent)} messages instead of {len(recorded['messages'])}"
    for index, (old, new) in enumerate(zip(recorded["messages"], sent)):
        if old != new:
            if not isinstance(old, dict):
                return f"message {index}: not a message record"
            field = next(k for k in ("role", "text", "images") if old.get(k) != new.get(k))
            return f"message {index}: {field}"
    return "unknown"
