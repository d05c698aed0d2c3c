"""Claude through the real ``anthropic`` SDK (messages API), the default provider.

Images go as base64 PNG blocks before the text of their turn; the system prompt is the
``system`` parameter. The SDK's own retries are switched off (``max_retries=0``) so that
:func:`with_retries` counts them and honours ``retry-after``. Long outputs stream (the SDK
refuses a non-streaming call whose ``max_tokens`` could outlast its timeout). The SDK has no
``temperature`` here (NOTES.md): anything a compatible server wants goes in ``extra_body``.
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

DEFAULT_MODEL = "claude-sonnet-4-5"


class AnthropicProvider:
    name = "anthropic"
    default_model = DEFAULT_MODEL

    def __init__(self, config: VLMConfig | None = None, sleep=time.sleep) -> None:
        self.config = config or VLMConfig()
        self._sleep = sleep
        self._client: Any = None
        self._client_for(self.config)  # a missing key is an error now, not at the first call

    def _client_for(self, config: VLMConfig):
        if self._client is None:
            import anthropic

            key = config.api_key or os.environ.get("ANTHROPIC_API_KEY")
            if not key:
                raise ProviderConfigError(
                    "the anthropic provider needs an API key: set ANTHROPIC_API_KEY (or "
                    "pass api_key), or choose another provider, e.g. --provider openai "
                    "--base-url http://localhost:8000/v1 for a local OpenAI-compatible server")
            self._client = anthropic.Anthropic(
                api_key=key, base_url=config.base_url or os.environ.get("ANTHROPIC_BASE_URL"),
                max_retries=0, timeout=config.timeout_s)
        return self._client

    @staticmethod
    def _content(message: Message) -> list[dict[str, Any]] | str:
        if not message.images:
            return message.text
        blocks: list[dict[str, Any]] = [
            {"type": "image", "source": {"type": "base64", "media_type": image.media_type,
                                         "data": base64.b64encode(image.png).decode("ascii")}}
            for image in message.images]
        blocks.append({"type": "text", "text": message.text})
        return blocks

    def request(self, messages: Sequence[Message], config: VLMConfig, system: str
                ) -> dict[str, Any]:
        """The keyword arguments of ``messages.create`` (also what tests inspect)."""
        kwargs: dict[str, Any] = {
            "model": config.model or DEFAULT_MODEL, "max_tokens": config.max_tokens,
            "messages": [{"role": m.role, "content": self._content(m)} for m in messages]}
        if system:
            kwargs["system"] = system
        if config.thinking:
            kwargs["thinking"] = dict(config.thinking)
        if config.effort:
            kwargs["output_config"] = {"effort": config.effort}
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
                if config.streaming():
                    with client.messages.stream(**kwargs) as stream:
                        final = stream.get_final_message()
                else:
                    final = client.messages.create(**kwargs)
            except MALFORMED_BODY_ERRORS as exc:
                raise malformed_reply(exc, "Anthropic messages") from exc
            return _read(final)

        (text, usage, model, stop), retries = with_retries(call, config, _classify,
                                                           sleep=self._sleep,
                                                           endpoint=str(client.base_url))
        return Reply(text, usage, time.perf_counter() - start, model, retries, stop)


def _read(final: Any) -> tuple[str, Usage, str, str]:
    """Text, usage, model and stop reason of a messages reply, checked: the SDK builds its
    objects without validation, so a server's ``{"content": null}`` reached ``join``."""
    content = getattr(final, "content", None)
    if not isinstance(content, list):
        raise ProviderError("the server's reply is not a readable Anthropic messages reply: "
                            "it has no list of content blocks")
    text = "".join(text_of(getattr(block, "text", None)) for block in content
                   if getattr(block, "type", "") == "text")
    usage = getattr(final, "usage", None)
    return (text, Usage(count_of(getattr(usage, "input_tokens", 0)),
                        count_of(getattr(usage, "output_tokens", 0))),
            text_of(getattr(final, "model", "")), text_of(getattr(final, "stop_reason", "")))


def _classify(exc: BaseException) -> RetryDecision:
    import anthropic

    return classify_sdk_error(exc, anthropic.APIStatusError, anthropic.APIConnectionError)
