"""Any OpenAI-compatible chat-completions server through the real ``openai`` SDK.

This is how local models run (vLLM, ollama, llama.cpp server): ``base_url`` points at the
server and a dummy key is used when none is set, since local servers ignore it. Images go
as ``data:image/png;base64`` URLs; the system prompt is the first message.
"""

from __future__ import annotations

import base64
import os
import time
from collections.abc import Sequence
from typing import Any

from .base import (
    MALFORMED_BODY_ERRORS,
    Image,
    Message,
    ProviderConfigError,
    ProviderError,
    Reply,
    RetryDecision,
    Usage,
    VLMConfig,
    classify_sdk_error,
    count_of,
    malformed_reply,
    text_of,
    with_images,
    with_retries,
)

DEFAULT_MODEL = "gpt-4o"
LOCAL_KEY = "sk-local-no-key"


class OpenAIProvider:
    name = "openai"
    default_model = DEFAULT_MODEL

    def __init__(self, config: VLMConfig | None = None, sleep=time.sleep) -> None:
        self.config = config or VLMConfig()
        self._sleep = sleep
        self._client: Any = None
        self._client_for(self.config)  # a missing key is an error now, not at the first call

    def _client_for(self, config: VLMConfig):
        if self._client is None:
            import openai

            base_url = config.base_url or os.environ.get("OPENAI_BASE_URL")
            key = config.api_key or os.environ.get("OPENAI_API_KEY")
            if not key and not base_url:
                raise ProviderConfigError(
                    "the openai provider needs OPENAI_API_KEY, or --base-url of an "
                    "OpenAI-compatible server (vLLM, ollama, llama.cpp), which needs no key")
            self._client = openai.OpenAI(api_key=key or LOCAL_KEY, base_url=base_url,
                                         max_retries=0, timeout=config.timeout_s)
        return self._client

    @staticmethod
    def _content(message: Message) -> list[dict[str, Any]] | str:
        if not message.images:
            return message.text
        parts: list[dict[str, Any]] = [{"type": "text", "text": message.text}]
        parts += [{"type": "image_url", "image_url": {
            "url": f"data:{image.media_type};base64,"
                   f"{base64.b64encode(image.png).decode('ascii')}"}} for image in message.images]
        return parts

    def request(self, messages: Sequence[Message], config: VLMConfig, system: str
                ) -> dict[str, Any]:
        body: list[dict[str, Any]] = [{"role": "system", "content": system}] if system else []
        body += [{"role": m.role, "content": self._content(m)} for m in messages]
        kwargs: dict[str, Any] = {"model": config.model or DEFAULT_MODEL, "messages": body,
                                  "max_tokens": config.max_tokens}
        if config.effort:
            kwargs["reasoning_effort"] = config.effort
        if config.extra_body:
            kwargs["extra_body"] = dict(config.extra_body)
        return kwargs

    def chat(self, messages: Sequence[Message], images: Sequence[Image] = (),
             config: VLMConfig | None = None, *, system: str = "") -> Reply:
        config = config or self.config
        client = self._client_for(config)
        kwargs = self.request(with_images(messages, images), config, system)
        start = time.perf_counter()

        def call():
            try:
                if not config.streaming():
                    return _read(client.chat.completions.create(**kwargs))
                return _read_stream(client.chat.completions.create(stream=True, **kwargs))
            except MALFORMED_BODY_ERRORS as exc:
                raise malformed_reply(exc, "OpenAI chat-completions") from exc

        (text, finish, model, usage), retries = with_retries(call, config, _classify,
                                                             sleep=self._sleep,
                                                             endpoint=str(client.base_url))
        return Reply(text, Usage(count_of(getattr(usage, "prompt_tokens", 0)),
                                 count_of(getattr(usage, "completion_tokens", 0))),
                     time.perf_counter() - start, model, retries, finish)


def _read(response: Any) -> tuple[str, str, str, Any]:
    """Text, finish reason, model and usage of a completion, checked field by field (the
    SDK builds its objects without validation)."""
    choices = getattr(response, "choices", None)
    if not choices or not isinstance(choices, list):
        raise ProviderError("the server's reply has no choices")
    message = getattr(choices[0], "message", None)
    if message is None:
        raise ProviderError("the server's reply is not a readable OpenAI chat-completions "
                            "reply: its first choice has no message")
    return (text_of(getattr(message, "content", "")),
            text_of(getattr(choices[0], "finish_reason", "")),
            text_of(getattr(response, "model", "")), getattr(response, "usage", None))


def _read_stream(chunks: Any) -> tuple[str, str, str, Any]:
    text, finish, model, usage, count = [], "", "", None, 0
    for chunk in chunks:
        count += 1
        model = text_of(getattr(chunk, "model", "")) or model
        usage = getattr(chunk, "usage", None) or usage
        choices = getattr(chunk, "choices", None)
        for choice in choices if isinstance(choices, list) else ():
            text.append(text_of(getattr(getattr(choice, "delta", None), "content", "")))
            finish = text_of(getattr(choice, "finish_reason", "")) or finish
    if not count:
        raise ProviderError("the server's streamed reply had no completion chunks "
                            "(not an OpenAI-compatible stream?)")
    return "".join(text), finish, model, usage


def _classify(exc: BaseException) -> RetryDecision:
    import openai

    return classify_sdk_error(exc, openai.APIStatusError, openai.APIConnectionError)
