"""A multi-turn conversation with a VLM, with its budget and its bookkeeping.

Both the constraint-writing reasoner and the VLM-only baseline talk to the model this way:
turns are appended to one message list (the model sees the whole conversation each time),
every turn is recorded in the transcript when there is one, and a cap on prompts and on
prompting time ends a conversation that goes nowhere (``ask`` returns None and says why in
``exhausted``). ``restart`` begins a new conversation (the no-feedback ablation).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence
from typing import Any

from .base import Image, Message, VLMConfig, VLMProvider
from .transcript import RecordingProvider, Transcript


class Conversation:
    def __init__(self, provider: VLMProvider, system: str, config: VLMConfig | None = None, *,
                 transcript: Transcript | None = None, max_prompts: int = 30,
                 max_prompt_time_s: float = 1800.0) -> None:
        self.provider = provider
        self.system = system
        self.config = config or VLMConfig()
        self.transcript = transcript
        self._recorder = (RecordingProvider(provider, transcript)
                          if transcript is not None else None)
        self.max_prompts = max_prompts
        self.max_prompt_time_s = max_prompt_time_s
        self.messages: list[Message] = []
        self.by_stage: Counter[str] = Counter()
        self.prompts = 0
        self.prompting_time_s = 0.0
        self.tokens = [0, 0]
        self.retries = 0
        self.conversations = 0
        self.exhausted: str | None = None

    def event(self, what: str, **data: Any) -> None:
        if self.transcript is not None:
            self.transcript.write("event", what=what, **data)

    def restart(self) -> None:
        self.messages = []
        self.conversations += 1

    def ask(self, text: str, stage: str, images: Sequence[Image] = ()) -> str | None:
        """Send ``text`` (with ``images``) as the next user turn; the reply's text, or None
        when a cap is reached. Provider errors (after the provider's retries) propagate."""
        if self.conversations == 0:
            self.conversations = 1
        if self.prompts >= self.max_prompts:
            self.exhausted = f"prompt limit of {self.max_prompts} reached"
        elif self.prompting_time_s >= self.max_prompt_time_s:
            self.exhausted = f"prompting time limit of {self.max_prompt_time_s:g} s reached"
        if self.exhausted:
            self.event("budget exhausted", reason=self.exhausted, stage=stage)
            return None
        self.messages.append(Message("user", text, tuple(images)))
        self.prompts += 1
        self.by_stage[stage] += 1
        start = time.perf_counter()
        try:
            if self._recorder is not None:
                reply = self._recorder.chat(self.messages, config=self.config,
                                            system=self.system,
                                            conversation=f"c{self.conversations}")
            else:
                reply = self.provider.chat(self.messages, config=self.config,
                                           system=self.system)
        except Exception:
            self.messages.pop()  # the turn was not answered: a retry resends it
            raise
        finally:
            self.prompting_time_s += time.perf_counter() - start
        self.retries += reply.retries
        self.tokens[0] += reply.usage.input_tokens
        self.tokens[1] += reply.usage.output_tokens
        self.messages.append(Message("assistant", reply.text))
        return reply.text

    @property
    def stats(self) -> dict[str, Any]:
        return {"prompts": self.prompts, "prompting_time_s": round(self.prompting_time_s, 6),
                "input_tokens": self.tokens[0], "output_tokens": self.tokens[1],
                "retries": self.retries, "conversations": self.conversations,
                "prompts_by_stage": dict(self.by_stage), "budget_exhausted": self.exhausted}
