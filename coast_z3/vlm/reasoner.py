"""The visual reasoning module (VRM): the VLM writes the constraints file, then revises it.

Two steps start a conversation (the paper's Section "Visual reasoning with VLMs"): the model
first says in words which plans would fail geometrically and what prevents that (with the
image, the PDDL, the geometry and the grasp specification), then writes the file in the
constraint API. Every file goes through the sandbox; while it is rejected the model is sent
the error with its line (*debug*). Planning feedback continues the same conversation:
*relax* when the planner finds no plan (quoting the unsat core), *revise* after K refinement
failures (quoting the K cached failures), *repair* when the planner cannot apply the file.
``fresh_conversations=True`` is the no-feedback ablation: each of those events starts a new
conversation from step 1 instead. Caps on attempts per stage, prompts and prompting time
keep a misbehaving model from running forever; every version of the file is kept.

The reasoner is the ``feedback`` of :class:`~coast_z3.refine.methods.VizCoastMethod`: the
refinement loop calls :meth:`relax`, :meth:`revise` and :meth:`repair`; ``None`` means "no
new file" and the loop carries on without one.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..constraints.model import ConstraintSet
from ..constraints.sandbox import SandboxLimits, run_sandboxed
from ..errors import ConstraintError
from .base import Image, ProviderError, VLMConfig, VLMProvider
from .context import ReasoningContext
from .conversation import Conversation
from .prompts import extract_constraints_file, render, template
from .transcript import Transcript

log = logging.getLogger("coast_z3.vlm")


@dataclass(frozen=True, slots=True)
class ReasonerLimits:
    debug_attempts: int = 3  # debug turns per file the model writes
    relax_attempts: int = 3
    revisions: int = 5
    repairs: int = 3
    max_prompts: int = 30
    max_prompt_time_s: float = 1800.0


@dataclass(frozen=True, slots=True)
class ConstraintVersion:
    version: int
    stage: str  # infer, debug, relax, revise, repair
    source: str
    accepted: bool
    error: str | None = None
    path: str | None = None


class VisualReasoner:
    def __init__(self, provider: VLMProvider, context: ReasoningContext,
                 config: VLMConfig | None = None, *, transcript: Transcript | None = None,
                 out_dir: str | os.PathLike | None = None,
                 limits: ReasonerLimits | None = None, sandbox: SandboxLimits | None = None,
                 fresh_conversations: bool = False) -> None:
        self.context = context
        self.limits = limits or ReasonerLimits()
        self.talk = Conversation(provider, template("system").strip(), config,
                                 transcript=transcript, max_prompts=self.limits.max_prompts,
                                 max_prompt_time_s=self.limits.max_prompt_time_s)
        self.transcript = transcript
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.sandbox = sandbox
        self.fresh_conversations = fresh_conversations
        self.versions: list[ConstraintVersion] = []
        self.current: ConstraintSet | None = None
        self.current_source: str | None = None
        self.problem: Any = context.problem_index
        self.errors: list[str] = []

    @property
    def conversations(self) -> int:
        return self.talk.conversations

    @property
    def stats(self) -> dict[str, Any]:
        return self.talk.stats | {
            "versions": len(self.versions),
            "accepted_versions": sum(v.accepted for v in self.versions),
            "provider_errors": list(self.errors)}

    def _ask(self, text: str, stage: str, images: Sequence[Image] = ()) -> str | None:
        return self.talk.ask(text, stage, images)

    def _event(self, what: str, **data: Any) -> None:
        self.talk.event(what, **data)

    # ------------------------------------------------------------------ files
    def _validate(self, source: str, stage: str) -> ConstraintSet:
        number = len(self.versions) + 1
        path = None
        filename = f"<constraints v{number}>"
        if self.out_dir is not None:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            path = self.out_dir / f"constraints_v{number}.py"
            path.write_text(source, encoding="utf-8")
            filename = str(path)
        try:
            result = run_sandboxed(source, self.context.domain, self.context.objects,
                                   filename=filename, limits=self.sandbox)
        except ConstraintError as error:
            self.versions.append(ConstraintVersion(number, stage, source, False, str(error),
                                                   None if path is None else str(path)))
            self._record_version()
            raise
        self.versions.append(ConstraintVersion(number, stage, source, True, None,
                                               None if path is None else str(path)))
        self._record_version()
        return result

    def _record_version(self) -> None:
        if self.transcript is not None:
            v = self.versions[-1]
            self.transcript.write("constraints", version=v.version, stage=v.stage,
                                  status="accepted" if v.accepted else "rejected",
                                  error=v.error, file=v.path, source=v.source)

    def _settle(self, reply: str | None, stage: str) -> ConstraintSet | None:
        """The file in ``reply``, debugged with the model until the sandbox accepts it."""
        for attempt in range(self.limits.debug_attempts + 1):
            if reply is None:
                return None
            source = extract_constraints_file(reply)
            if source is None:
                prompt = render("no_code")
            else:
                try:
                    constraints = self._validate(source, stage if attempt == 0 else "debug")
                except ConstraintError as error:
                    prompt = render("debug", error=str(error), where=_quote(source, error.line))
                else:
                    self.current, self.current_source = constraints, source
                    return constraints
            if attempt == self.limits.debug_attempts:
                break
            reply = self._ask(prompt, "debug")
        self._event("gave up debugging", stage=stage, attempts=self.limits.debug_attempts)
        return None

    # ------------------------------------------------------------------ the stages
    def infer(self) -> ConstraintSet | None:
        """Steps 1 and 2 in a new conversation; the accepted constraint set, or None."""
        self.talk.restart()
        ctx = self.context
        try:
            analysis = self._ask(render(
                "analyze", domain_pddl=ctx.domain_pddl, problem_pddl=ctx.problem_pddl,
                description=ctx.description, grasp_specification=ctx.grasp_specification),
                "infer", images=(ctx.image,))
            if analysis is None:
                return None
            written = self._ask(render("write", api=template("api").strip(),
                                       example=ctx.example_constraints), "infer")
            return self._settle(written, "infer")
        except ProviderError as error:
            self._outage(error)
            raise

    def relax(self, reason: str, conflicting: Sequence[dict[str, Any]],
              constraints: ConstraintSet) -> ConstraintSet | None:
        """No plan under the constraints: ask for a less restrictive file."""
        del constraints
        if self.talk.by_stage["relax"] >= self.limits.relax_attempts:
            return None
        self._event("no plan", reason=reason, conflicting=[c.get("id") for c in conflicting])

        def prompt() -> str:
            lines = [f"- {c.get('id')} ({c.get('kind')}, line {c.get('line')}): "
                     f"{c.get('reason') or 'no reason given'}\n"
                     f"    {_line(self.current_source, c)}" for c in conflicting]
            conflicts = "\n".join(lines) or ("(the planner reported no core: the constraints "
                                             "may be too strong together with the goal)")
            return render("relax", problem=self.problem, reason=reason, conflicts=conflicts)

        return self._feedback(prompt, "relax")

    def revise(self, failures: Sequence[Any], constraints: ConstraintSet
               ) -> ConstraintSet | None:
        """K refinement failures under the constraints: ask for a revision from all of them."""
        del constraints
        if self.talk.by_stage["revise"] >= self.limits.revisions:
            return None
        self._event("refinement failures", count=len(failures),
                    streams=[getattr(f, "stream", "?") for f in failures])
        return self._feedback(lambda: render(
            "revise", problem=self.problem, count=len(failures),
            entries="\n\n".join(format_failure(i + 1, f) for i, f in enumerate(failures))),
            "revise")

    def repair(self, error: Exception, constraints: ConstraintSet) -> ConstraintSet | None:
        """The planner raised while applying the constraints: send the error."""
        del constraints
        if self.talk.by_stage["repair"] >= self.limits.repairs:
            return None
        self._event("constraints error", error=str(error))
        return self._feedback(lambda: render("repair", problem=self.problem, error=str(error)),
                              "repair")

    def _feedback(self, prompt: Callable[[], str], stage: str) -> ConstraintSet | None:
        """The feedback turn of ``stage`` in this conversation, or (no-feedback ablation) a new
        conversation from step 1, where the feedback content is never written."""
        if self.fresh_conversations:
            self.talk.by_stage[stage] += 1
            return self._fresh()
        try:
            return self._settle(self._ask(prompt(), stage), stage)
        except ProviderError as error:  # mid-run outage: planning goes on without a revision
            self._outage(error)
            return None

    def _fresh(self) -> ConstraintSet | None:
        try:
            return self.infer()
        except ProviderError:
            return None

    def _outage(self, error: ProviderError) -> None:
        message = f"{error} (status {error.status}, {error.retries} retries)"
        self.errors.append(message)
        self._event("provider error", error=message)
        log.warning("VLM call failed: %s", message)


def _quote(source: str, line: int | None) -> str:
    if line is None:
        return ""
    lines = source.splitlines()
    if 1 <= line <= len(lines):
        return f"Line {line} of the file is:\n    {lines[line - 1].strip()}"
    return ""


def _line(source: str | None, record: dict[str, Any]) -> str:
    line = record.get("line")
    if source is None or not isinstance(line, int):
        return ""
    lines = source.splitlines()
    return lines[line - 1].strip() if 1 <= line <= len(lines) else ""


def format_failure(number: int, failure: Any, max_facts: int = 40) -> str:
    """One feedback-cache entry as text: the plan, where it failed, the stream, the state."""
    plan = getattr(failure, "plan", ()) or ()
    steps = "\n".join(f"  {i}. ({' '.join((name, *args))})" for i, (name, args) in
                      enumerate(plan))
    name, args = failure.action
    facts = sorted(str(a) for a in failure.state)
    shown = " ".join(facts[:max_facts]) + (f" ... ({len(facts) - max_facts} more)"
                                            if len(facts) > max_facts else "")
    inputs = ", ".join(repr(v) for v in failure.inputs)
    return (f"Failure {number}:\n task plan:\n{steps or '  (not recorded)'}\n"
            f" failed at step {failure.step}: ({' '.join((name, *args))})\n"
            f" stream {failure.stream} produced no output for inputs ({inputs})\n"
            f" state before step {failure.step}: {shown}")
