"""Conversations written as they happen: one JSON record per line, images beside by hash.

A transcript is the only record of what a model was asked and answered, so every record is
flushed when written: an interrupted run keeps every reply it received. Records have a
``kind``: ``start``, ``request`` (system prompt, messages, images by SHA-256, settings
without the key), ``reply`` (text, usage, latency, retries), ``error``, ``constraints`` (a
version of the constraints file and whether it was accepted) and ``event`` (what the loop
did: feedback sent, planner outcomes). The PNGs go to ``<transcript>.images/<sha256>.png``.
:class:`RecordingProvider` wraps any provider to write requests and replies;
:class:`~coast_z3.vlm.scripted.ReplayProvider` reads them back.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..jsonl import open_for_append, read_jsonl
from .base import Image, Message, Reply, VLMConfig, VLMProvider, with_images


def message_record(message: Message) -> dict[str, Any]:
    return {"role": message.role, "text": message.text,
            "images": [image.sha256 for image in message.images]}


class Transcript:
    """Appends records to ``path`` (JSONL). Reopening an existing file appends."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.images_dir = self.path.with_name(self.path.name + ".images")
        self._handle = open_for_append(self.path)  # long-lived; a torn last line is cut
        self.turns = 0

    def write(self, kind: str, **data: Any) -> None:
        record = {"kind": kind, "time": round(time.time(), 3), **data}
        self._handle.write(json.dumps(record, sort_keys=False) + "\n")
        self._handle.flush()
        os.fsync(self._handle.fileno())

    def save_image(self, image: Image) -> Path:
        self.images_dir.mkdir(parents=True, exist_ok=True)
        target = self.images_dir / f"{image.sha256}.png"
        if not target.exists():
            target.write_bytes(image.png)
        return target

    def close(self) -> None:
        self._handle.close()

    def __enter__(self) -> Transcript:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class RecordingProvider:
    """``inner`` with every request and reply (or error) written to ``transcript``."""

    def __init__(self, inner: VLMProvider, transcript: Transcript) -> None:
        self.inner = inner
        self.transcript = transcript
        self.name = inner.name
        self.default_model = getattr(inner, "default_model", "")

    def chat(self, messages: Sequence[Message], images: Sequence[Image] = (),
             config: VLMConfig | None = None, *, system: str = "",
             conversation: str = "main") -> Reply:
        messages = with_images(messages, images)
        turn = self.transcript.turns
        self.transcript.turns += 1
        for message in messages:
            for image in message.images:
                self.transcript.save_image(image)
        self.transcript.write("request", turn=turn, conversation=conversation, system=system,
                              messages=[message_record(m) for m in messages],
                              config=(config.public() if config else None))
        try:
            reply = self.inner.chat(messages, config=config, system=system)
        except Exception as exc:
            self.transcript.write("error", turn=turn, conversation=conversation,
                                  error=f"{type(exc).__name__}: {exc}")
            raise
        self.transcript.write("reply", turn=turn, conversation=conversation, text=reply.text,
                              usage={"input_tokens": reply.usage.input_tokens,
                                     "output_tokens": reply.usage.output_tokens},
                              latency_s=round(reply.latency_s, 6), model=reply.model,
                              retries=reply.retries, stop_reason=reply.stop_reason)
        return reply


def read_transcript(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The records of a transcript; a torn last line (a run killed mid-write) is skipped."""
    return read_jsonl(path)


def show(path: str | os.PathLike, width: int = 100) -> str:
    """A transcript for people: each turn's prompt and reply, constraint versions, events."""
    out: list[str] = []
    rule = "-" * width
    for record in read_transcript(path):
        kind = record.get("kind")
        if kind == "start":
            out.append(f"== run: {json.dumps(record.get('run', {}), sort_keys=True)}")
        elif kind == "request":
            out.append(rule)
            last = record["messages"][-1] if record.get("messages") else {}
            images = f" [{len(last.get('images', []))} image(s)]" if last.get("images") else ""
            out.append(f">> turn {record['turn']} ({record.get('conversation', 'main')}), "
                       f"{len(record['messages'])} message(s){images}")
            out.append(last.get("text", ""))
        elif kind == "reply":
            usage = record.get("usage", {})
            out.append(f"<< reply to turn {record['turn']} ({record.get('latency_s', 0):.2f} s, "
                       f"{usage.get('input_tokens', 0)} in / {usage.get('output_tokens', 0)} "
                       f"out tokens, {record.get('retries', 0)} retries)")
            out.append(record.get("text", ""))
        elif kind == "error":
            out.append(f"!! turn {record['turn']} failed: {record.get('error')}")
        elif kind == "constraints":
            status = record.get("status")
            extra = f": {record['error']}" if record.get("error") else ""
            out.append(f"== constraints version {record.get('version')} {status}{extra}"
                       + (f" ({record['file']})" if record.get("file") else ""))
        elif kind == "event":
            data = {k: v for k, v in record.items() if k not in ("kind", "time")}
            out.append(f"== {data.pop('what', 'event')}: {json.dumps(data, sort_keys=True)}")
    return "\n".join(out)
