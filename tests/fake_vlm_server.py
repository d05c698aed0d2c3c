"""A fake VLM server on 127.0.0.1 for offline tests: it speaks the Anthropic messages wire
format (``POST /v1/messages``, JSON or server-sent events) and the OpenAI chat-completions
format (``POST /v1/chat/completions``, JSON or ``data:`` chunks), so the real SDK clients
talk to it over real HTTP.

Each server answers from a queue of scripted outcomes: a reply text (or a function of the
request body), an HTTP error status with headers (429 with retry-after, 529 overloaded), or
malformed bytes. Every request (path, headers, JSON body) is recorded for the test to check.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any


@dataclass
class Outcome:
    text: str | Callable[[dict], str] | None = None
    status: int = 200
    headers: dict[str, str] = field(default_factory=dict)
    raw: bytes | None = None  # malformed body, sent as is


def reply(text) -> Outcome:
    return Outcome(text=text)


def error(status: int, retry_after: float | None = None) -> Outcome:
    headers = {} if retry_after is None else {"retry-after": str(retry_after)}
    return Outcome(status=status, headers=headers)


def malformed() -> Outcome:
    return Outcome(raw=b"{this is not json")


class FakeVLMServer:
    def __init__(self) -> None:
        self.outcomes: list[Outcome] = []
        self.requests: list[dict[str, Any]] = []
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # keep test output clean
                pass

            def do_POST(self):  # noqa: N802 - http.server's name
                length = int(self.headers.get("content-length", 0))
                body = json.loads(self.rfile.read(length) or b"{}")
                server.requests.append({"path": self.path, "headers": {k.lower(): v for k, v in self.headers.items()},
                                        "body": body})
                outcome = server.outcomes.pop(0) if server.outcomes else reply("(no script)")
                if outcome.raw is not None:
                    self._send(200, outcome.raw, "application/json")
                elif outcome.status != 200:
                    payload = {"type": "error", "error": {
                        "type": "overloaded_error" if outcome.status == 529
                        else "rate_limit_error", "message": f"status {outcome.status}"}}
                    self._send(outcome.status, json.dumps(payload).encode(),
                               "application/json", outcome.headers)
                else:
                    text = outcome.text(body) if callable(outcome.text) else outcome.text
                    if self.path.endswith("/messages"):
                        self._anthropic(body, text)
                    else:
                        self._openai(body, text)

            def _send(self, status, data, content_type, headers=None):
                self.send_response(status)
                self.send_header("content-type", content_type)
                self.send_header("content-length", str(len(data)))
                for key, value in (headers or {}).items():
                    self.send_header(key, value)
                self.end_headers()
                self.wfile.write(data)

            def _events(self, chunks: list[bytes]):
                data = b"".join(chunks)
                self._send(200, data, "text/event-stream")

            def _anthropic(self, body, text):
                usage = {"input_tokens": 11, "output_tokens": len(text.split())}
                message = {"id": "msg_fake", "type": "message", "role": "assistant",
                           "model": body.get("model", "fake"), "stop_reason": "end_turn",
                           "stop_sequence": None, "usage": usage,
                           "content": [{"type": "text", "text": text}]}
                if not body.get("stream"):
                    self._send(200, json.dumps(message).encode(), "application/json")
                    return
                start = dict(message, content=[], stop_reason=None,
                             usage={"input_tokens": 11, "output_tokens": 0})

                def event(name, data):
                    return f"event: {name}\ndata: {json.dumps(data)}\n\n".encode()

                half = len(text) // 2
                self._events([
                    event("message_start", {"type": "message_start", "message": start}),
                    event("content_block_start", {"type": "content_block_start", "index": 0,
                                                  "content_block": {"type": "text", "text": ""}}),
                    event("content_block_delta", {"type": "content_block_delta", "index": 0,
                                                  "delta": {"type": "text_delta",
                                                            "text": text[:half]}}),
                    event("content_block_delta", {"type": "content_block_delta", "index": 0,
                                                  "delta": {"type": "text_delta",
                                                            "text": text[half:]}}),
                    event("content_block_stop", {"type": "content_block_stop", "index": 0}),
                    event("message_delta", {"type": "message_delta",
                                            "delta": {"stop_reason": "end_turn",
                                                      "stop_sequence": None},
                                            "usage": {"output_tokens": usage["output_tokens"]}}),
                    event("message_stop", {"type": "message_stop"})])

            def _openai(self, body, text):
                usage = {"prompt_tokens": 13, "completion_tokens": len(text.split()),
                         "total_tokens": 13 + len(text.split())}
                if not body.get("stream"):
                    payload = {"id": "chatcmpl-fake", "object": "chat.completion",
                               "created": 0, "model": body.get("model", "fake"),
                               "choices": [{"index": 0, "finish_reason": "stop",
                                            "message": {"role": "assistant", "content": text}}],
                               "usage": usage}
                    self._send(200, json.dumps(payload).encode(), "application/json")
                    return

                def chunk(delta, finish=None, with_usage=False):
                    data = {"id": "chatcmpl-fake", "object": "chat.completion.chunk",
                            "created": 0, "model": body.get("model", "fake"),
                            "choices": [{"index": 0, "delta": delta, "finish_reason": finish}]}
                    if with_usage:
                        data["usage"] = usage
                    return f"data: {json.dumps(data)}\n\n".encode()

                half = len(text) // 2
                self._events([chunk({"role": "assistant", "content": text[:half]}),
                              chunk({"content": text[half:]}),
                              chunk({}, "stop", with_usage=True), b"data: [DONE]\n\n"])

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.port = self.httpd.server_address[1]
        self.thread = threading.Thread(target=self.httpd.serve_forever, args=(0.05,), daemon=True)
        self.thread.start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
