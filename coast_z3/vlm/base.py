"""The provider protocol: one multi-turn chat call with images, the same for every VLM.

A conversation is a tuple of :class:`Message` (user and assistant turns, each with the
images it was sent with) plus a system prompt; a call returns a :class:`Reply` with the text,
the token usage, the latency and how many retries it took. Providers are registered by name
(:func:`create_provider`); the SDK-backed ones retry overloads themselves (:func:`with_retries`)
so that every retry is counted and reported rather than hidden inside the SDK.
"""

from __future__ import annotations

import hashlib
import logging
import random
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, TypeVar

from ..errors import CoastZ3Error

log = logging.getLogger("coast_z3.vlm")
T = TypeVar("T")
DEFAULT_MAX_TOKENS = 16000
DEFAULT_TIMEOUT_S = 600.0


class ProviderError(CoastZ3Error):
    """A VLM call failed for good: the server kept failing after the retries, refused the
    request, or answered something unreadable. ``status`` is the HTTP status when known."""

    def __init__(self, message: str, *, status: int | None = None, retries: int = 0) -> None:
        super().__init__(message)
        self.status = status
        self.retries = retries


class ProviderConfigError(CoastZ3Error):
    """A provider cannot be set up as asked (no API key, unknown provider, bad option)."""


@dataclass(frozen=True, slots=True)
class Image:
    """A PNG image; identified by the SHA-256 of its bytes in transcripts."""

    png: bytes
    media_type: str = "image/png"

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.png).hexdigest()


_SURROGATE = re.compile("[\ud800-\udfff]")


def clean_text(text: str) -> str:
    """``text`` with lone surrogates (``\\ud800`` in a server's JSON decodes to one) replaced
    by U+FFFD: they cannot be encoded as UTF-8, so a reply holding one made the next request,
    the transcript and the written constraints file fail with ``UnicodeEncodeError``. A
    Python string never holds a valid pair as two code points, so every match is lone."""
    return _SURROGATE.sub("\ufffd", text) if _SURROGATE.search(text) else text


@dataclass(frozen=True, slots=True)
class Message:
    role: str  # "user" or "assistant"
    text: str
    images: tuple[Image, ...] = ()

    def __post_init__(self) -> None:
        if self.role not in ("user", "assistant"):
            raise ValueError(f"a message role is 'user' or 'assistant', not {self.role!r}")
        object.__setattr__(self, "text", clean_text(self.text))  # what goes to the model


@dataclass(frozen=True, slots=True)
class Usage:
    input_tokens: int = 0
    output_tokens: int = 0


@dataclass(frozen=True, slots=True)
class Reply:
    text: str
    usage: Usage = Usage()
    latency_s: float = 0.0
    model: str = ""
    retries: int = 0
    stop_reason: str = ""

    def __post_init__(self) -> None:
        # every provider's text is clean before anyone stores it or sends it back
        object.__setattr__(self, "text", clean_text(self.text))


@dataclass(frozen=True, slots=True)
class VLMConfig:
    """How to call the model. ``thinking`` passes through to providers that have it
    (Anthropic: ``{"type": "enabled", "budget_tokens": N}`` or ``{"type": "adaptive"}``);
    ``effort`` is Anthropic's ``output_config`` effort or OpenAI's ``reasoning_effort``.
    ``stream`` None streams when ``max_tokens`` is large (the Anthropic SDK refuses long
    non-streaming calls). The key is never written to transcripts."""

    model: str = ""
    max_tokens: int = DEFAULT_MAX_TOKENS
    timeout_s: float = DEFAULT_TIMEOUT_S
    max_retries: int = 4
    backoff_s: float = 1.0
    max_backoff_s: float = 60.0
    thinking: dict[str, Any] | None = None
    effort: str | None = None
    stream: bool | None = None
    base_url: str | None = None
    api_key: str | None = field(default=None, repr=False)
    extra_body: dict[str, Any] | None = None

    def streaming(self) -> bool:
        return self.stream if self.stream is not None else self.max_tokens > 4096

    def public(self) -> dict[str, Any]:
        """The settings as JSON for the transcript, without the key."""
        return {"model": self.model, "max_tokens": self.max_tokens, "timeout_s": self.timeout_s,
                "max_retries": self.max_retries, "thinking": self.thinking,
                "effort": self.effort, "stream": self.streaming(), "base_url": self.base_url,
                "extra_body": self.extra_body}


class VLMProvider(Protocol):
    name: str
    default_model: str

    def chat(self, messages: Sequence[Message], images: Sequence[Image] = (),
             config: VLMConfig | None = None, *, system: str = "") -> Reply:
        """One model call on the conversation ``messages`` (ending with a user turn);
        ``images`` are added to that last user turn."""


def with_images(messages: Sequence[Message], images: Sequence[Image]) -> list[Message]:
    """``messages`` with ``images`` attached to the last user turn (checked to exist)."""
    out = list(messages)
    if not out or out[-1].role != "user":
        raise ValueError("a conversation sent to a VLM ends with a user message")
    if images:
        last = out[-1]
        out[-1] = Message("user", last.text, last.images + tuple(images))
    return out


@dataclass(frozen=True, slots=True)
class RetryDecision:
    retry: bool
    status: int | None = None
    after_s: float | None = None  # the server's retry-after, when it sent one


def with_retries(call: Callable[[], T], config: VLMConfig,
                 classify: Callable[[BaseException], RetryDecision], *,
                 sleep: Callable[[float], None] = time.sleep,
                 rng: random.Random | None = None, endpoint: str | None = None
                 ) -> tuple[T, int]:
    """``call()`` with up to ``config.max_retries`` retries on errors ``classify`` calls
    transient, waiting the server's retry-after or an exponential backoff with jitter.
    Returns the result and the number of retries; raises :class:`ProviderError` at the end,
    naming ``endpoint`` (the server's URL: a dead local server is then easy to spot)."""
    rng = rng or random.Random(0)
    retries = 0
    while True:
        try:
            return call(), retries
        except Exception as exc:
            decision = classify(exc)
            if isinstance(exc, ProviderError) and not decision.retry:
                exc.retries = retries  # already says what was wrong (a malformed reply)
                raise
            if not decision.retry or retries >= config.max_retries:
                what = f"gave up after {retries} retries: " if decision.retry else ""
                where = f" (server {endpoint})" if endpoint else ""
                raise ProviderError(f"{what}{type(exc).__name__}: {exc}{where}",
                                    status=decision.status, retries=retries) from exc
            wait = decision.after_s
            if wait is None:
                wait = config.backoff_s * (2 ** retries) * (0.5 + rng.random() / 2)
            wait = min(max(wait, 0.0), config.max_backoff_s)
            retries += 1
            log.warning("VLM call failed (%s, status %s); retry %d/%d in %.1f s",
                        type(exc).__name__, decision.status, retries, config.max_retries, wait)
            sleep(wait)


#: What an SDK raises while it reads a body that is not its API's reply: its stream
#: accumulators assert on event order, index content blocks, and decode JSON.
MALFORMED_BODY_ERRORS = (AssertionError, IndexError, KeyError, TypeError, ValueError,
                         AttributeError, RuntimeError)


def malformed_reply(exc: BaseException, api: str) -> ProviderError:
    """The error for a reply the SDK could not read, saying what was wrong (an empty
    ``AssertionError`` said nothing)."""
    if isinstance(exc, AssertionError):
        detail = "the stream ended before a complete message (no message_start event?)"
    elif isinstance(exc, ValueError) and "Expecting" in str(exc):
        detail = f"an event's data is not JSON ({exc})"
    else:
        detail = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    return ProviderError(f"the server's reply is not a readable {api} reply: {detail}")


def text_of(value: Any) -> str:
    """A text field of a reply: the string, or '' for anything else a server sent."""
    return value if isinstance(value, str) else ""


def count_of(value: Any) -> int:
    """A token count of a reply: a non-negative integer, or 0 for anything else."""
    return value if isinstance(value, int) and not isinstance(value, bool) and value >= 0 else 0


#: HTTP statuses worth another try: timeout, conflict, rate limit, server errors, overload
TRANSIENT_STATUSES = frozenset({408, 409, 429, 500, 502, 503, 504, 529})


def classify_sdk_error(exc: BaseException, status_error: type, connection_error: type
                       ) -> RetryDecision:
    """The retry decision for an SDK exception; both SDKs have a status error (with
    ``status_code`` and ``response``) and a connection error (timeouts included)."""
    if isinstance(exc, status_error):
        status = exc.status_code  # type: ignore[attr-defined]
        return RetryDecision(status in TRANSIENT_STATUSES or status >= 500, status,
                             retry_after(getattr(getattr(exc, "response", None), "headers",
                                                 None)))
    if isinstance(exc, connection_error):
        return RetryDecision(True)
    return RetryDecision(False)


def retry_after(headers: Any) -> float | None:
    """Seconds from a ``retry-after`` (or ``retry-after-ms``) header, when present."""
    if headers is None:
        return None
    for name, scale in (("retry-after-ms", 1e-3), ("retry-after", 1.0)):
        value = headers.get(name)
        if value is None:
            continue
        try:
            return float(value) * scale
        except ValueError:
            continue
    return None


_PROVIDERS: dict[str, str] = {
    "anthropic": "coast_z3.vlm.anthropic_provider:AnthropicProvider",
    "openai": "coast_z3.vlm.openai_provider:OpenAIProvider",
    "scripted": "coast_z3.vlm.scripted:ScriptedProvider",
    "replay": "coast_z3.vlm.scripted:ReplayProvider",
}


def provider_names() -> tuple[str, ...]:
    return tuple(_PROVIDERS)


def create_provider(name: str, **options: Any) -> VLMProvider:
    """The provider registered as ``name``, built with ``options``."""
    import importlib

    target = _PROVIDERS.get(name)
    if target is None:
        raise ProviderConfigError(f"unknown VLM provider {name!r}; available: "
                                  f"{', '.join(_PROVIDERS)}")
    module, _, cls = target.partition(":")
    return getattr(importlib.import_module(module), cls)(**options)
