"""The VLM-only baseline: the model writes the task plan itself; streams ground it.

The model gets the PDDL domain and problem, the image, the geometry and the grasp
specification and answers with a plan (``?`` for values streams will produce). The plan is
parsed, ground on the optimistic task and refined (:mod:`coast_z3.refine.skeleton`). On any
failure the model is re-prompted with the same feedback content as VIZ-COAST's (the line that
did not parse, the step that is not applicable and why, or the refinement failure with the
plan, the stream and the state), in the same conversation, or in a fresh one for the
no-feedback variant. No task planner is involved, so the planning time is zero and the
prompting time is what it costs.
"""

from __future__ import annotations

import time
from typing import Any

from ..refine.defaults import DEFAULT_MAX_TIME_S
from ..refine.result import RefinementStatus
from ..streams.language import INF, Certificate, PDDLProblem, Solution
from ..streams.problem import load, problem_pddl
from .base import Image, ProviderError, VLMConfig, VLMProvider
from .context import ReasoningContext
from .conversation import Conversation
from .prompts import extract_plan, render, template
from .reasoner import format_failure
from .transcript import Transcript


def solve_vlm_only(problem: PDDLProblem, context: ReasoningContext, provider: VLMProvider,
                   config: VLMConfig | None = None, *, transcript: Transcript | None = None,
                   max_prompts: int = 10, max_time: float = DEFAULT_MAX_TIME_S,
                   seed: int = 0,
                   fresh_conversations: bool = False) -> Solution:
    """Ask for plans until one refines, the prompt budget is spent or time runs out."""
    from ..refine.skeleton import SkeletonRefiner

    start = time.perf_counter()
    deadline = time.monotonic() + max_time
    loaded = load(problem, seed=seed)
    refiner = SkeletonRefiner(loaded, deadline=deadline)
    talk = Conversation(provider, template("system").strip(), config, transcript=transcript,
                        max_prompts=max_prompts)
    first = render("plan", domain_pddl=context.domain_pddl, problem_pddl=problem_pddl(loaded),
                   description=context.description,
                   grasp_specification=context.grasp_specification)
    failures = 0
    outcomes: list[str] = []
    status, reason = RefinementStatus.UNSOLVABLE, "no plan"
    images: tuple[Image, ...]
    prompt, stage, images = first, "plan", (context.image,)
    while True:
        if time.monotonic() > deadline:
            status, reason = RefinementStatus.TIMEOUT, f"time limit of {max_time} s reached"
            break
        try:
            reply = talk.ask(prompt, stage, images)
        except ProviderError as error:
            status, reason = RefinementStatus.ERROR, f"VLM call failed: {error}"
            break
        if reply is None:
            reason = f"{talk.exhausted}; last outcome: {outcomes[-1] if outcomes else 'none'}"
            break
        text = extract_plan(reply) or ""
        outcome = refiner.try_plan(text, filename=f"<plan {talk.prompts}>")
        outcomes.append(outcome.status)
        talk.event("plan outcome", status=outcome.status, reason=outcome.reason)
        if outcome.status == "solved" and outcome.plan is not None:
            stats = _stats(talk, refiner, failures, outcomes, start)
            stats.update(status=RefinementStatus.SOLVED.json_status, reason=outcome.reason,
                         preimage=outcome.preimage)
            facts = [tuple(f) for f in problem.init] + list(outcome.preimage or [])
            return Solution(outcome.plan, float(len(outcome.plan)),
                            Certificate(facts, list(outcome.preimage or [])), stats)
        if outcome.status == "refinement-failure":
            failures += 1
            feedback = ("the plan failed to refine:\n"
                        + format_failure(failures, outcome.failure))
        else:
            feedback = outcome.reason
        if fresh_conversations:
            talk.restart()
            prompt, stage, images = first, "plan", (context.image,)
        else:
            prompt, stage, images = render("plan_feedback", feedback=feedback), "feedback", ()
    stats = _stats(talk, refiner, failures, outcomes, start)
    stats.update(status=status.json_status, reason=reason)
    return Solution(None, INF, Certificate([], []), stats)


def _stats(talk: Conversation, refiner: Any, failures: int, outcomes: list[str],
           start: float) -> dict[str, Any]:
    vlm = talk.stats
    return {"method": "vlm-only", "planner": "vlm", "refinement_failures": failures,
            "planning_time_s": 0.0, "planner_calls": 0, "constraints_learned": 0,
            "sampling_time_s": refiner.stats.time_s, "stream_calls": refiner.stats.calls,
            "prompting_time_s": vlm["prompting_time_s"], "vlm": vlm,
            "plan_outcomes": outcomes, "total_time_s": time.perf_counter() - start}
