"""Inference and planning together, for the command line and for scripts.

``make_provider`` turns command-line style options into a provider and its settings;
``infer_constraints`` runs the two steps (and the debug turns) and writes the accepted file;
``solve_with_vlm`` runs one problem with ``viz-coast`` (the reasoner as the loop's feedback),
``no-feedback`` (the same, fresh conversations) or ``vlm-only``. Both take the problem as a
:class:`~coast_z3.domains.context.ProblemContext`, which any domain gives (a registered one:
``get_domain(name).context(index)``). A reasoner passed in is reused: its constraints persist
across problems of a domain, as in the paper (prompted once on the first problem, the file
reused on the rest).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..constraints.loader import load_constraints
from ..domains.context import ProblemContext
from ..errors import CoastZ3Error, SourceError
from ..refine.defaults import DEFAULT_FEEDBACK_SIZE, DEFAULT_MAX_FAILURES, DEFAULT_MAX_TIME_S
from ..refine.result import RefinementStatus
from ..refine.solve import solve
from ..streams.language import INF, Certificate, Solution
from ..streams.problem import load, named_problem
from ..textfile import read_text_file
from .base import (
    DEFAULT_MAX_TOKENS,
    DEFAULT_TIMEOUT_S,
    ProviderConfigError,
    VLMConfig,
    VLMProvider,
    create_provider,
)
from .baselines import solve_vlm_only
from .context import reasoning_context
from .reasoner import ReasonerLimits, VisualReasoner
from .transcript import Transcript

VLM_METHODS = ("viz-coast", "no-feedback", "vlm-only")
MAX_SCRIPT_BYTES = 16_000_000  # a scripted conversation's replies, as JSON


def make_provider(name: str, *, model: str | None = None, base_url: str | None = None,
                  api_key: str | None = None, script: str | os.PathLike | None = None,
                  replay: str | os.PathLike | None = None, max_tokens: int | None = None,
                  effort: str | None = None, thinking_budget: int | None = None,
                  stream: bool | None = None, timeout_s: float | None = None
                  ) -> tuple[VLMProvider, VLMConfig]:
    thinking = None
    if thinking_budget:
        if thinking_budget < 1024:
            raise ProviderConfigError("--thinking-budget is at least 1024 tokens")
        thinking = {"type": "enabled", "budget_tokens": int(thinking_budget)}
    config = VLMConfig(model=model or "", base_url=base_url, api_key=api_key,
                       max_tokens=max_tokens or DEFAULT_MAX_TOKENS, effort=effort,
                       thinking=thinking, stream=stream,
                       timeout_s=timeout_s or DEFAULT_TIMEOUT_S)
    if name == "scripted":
        if script is None:
            raise ProviderConfigError("the scripted provider needs --script FILE (a JSON list "
                                      "of reply texts)")
        text = read_text_file(script, max_bytes=MAX_SCRIPT_BYTES, error=SourceError,
                              what="script")
        try:
            replies = json.loads(text)
        except (json.JSONDecodeError, RecursionError) as error:
            why = "nested too deeply" if isinstance(error, RecursionError) else str(error)
            raise ProviderConfigError(f"cannot read the script {script}: {why}") from None
        if not isinstance(replies, list) or not all(isinstance(r, str) for r in replies):
            raise ProviderConfigError(f"{script}: a script is a JSON list of strings")
        return create_provider("scripted", replies=replies, config=config), config
    if name == "replay":
        if replay is None:
            raise ProviderConfigError("the replay provider needs --replay TRANSCRIPT.jsonl")
        return create_provider("replay", transcript=replay, config=config), config
    return create_provider(name, config=config), config


@dataclass
class InferResult:
    constraints: Any  # ConstraintSet | None
    source: str | None
    reasoner: VisualReasoner
    out: str | None
    transcript: str | None


def infer_constraints(example: ProblemContext, provider: VLMProvider, config: VLMConfig, *,
                      out: str | os.PathLike, transcript: str | os.PathLike | None = None,
                      limits: ReasonerLimits | None = None) -> InferResult:
    """Steps 1 and 2 (plus debug turns) on the problem ``example``; the accepted file goes to
    ``out``, the transcript to ``transcript`` (default ``<out>.transcript.jsonl``) and every
    version to ``<out>.versions/``."""
    out = Path(out)
    log_path = Path(transcript) if transcript else out.with_name(out.name + ".transcript.jsonl")
    context = reasoning_context(example)
    with Transcript(log_path) as record:
        record.write("start", run={"command": "infer", "domain": example.domain,
                                   "problem": example.name,
                                   "provider": provider.name, "config": config.public()})
        reasoner = VisualReasoner(provider, context, config, transcript=record,
                                  out_dir=out.with_name(out.name + ".versions"), limits=limits)
        constraints = reasoner.infer()
    if constraints is not None and reasoner.current_source is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(reasoner.current_source, encoding="utf-8")
    return InferResult(constraints, reasoner.current_source, reasoner,
                       str(out) if constraints is not None else None, str(log_path))


def solve_with_vlm(example: ProblemContext, method: str, provider: VLMProvider | None,
                   config: VLMConfig | None = None, *, planner: str = "auto",
                   constraints_file: str | os.PathLike | None = None, seed: int = 0,
                   max_time: float = DEFAULT_MAX_TIME_S,
                   feedback_size: int = DEFAULT_FEEDBACK_SIZE,
                   max_failures: int = DEFAULT_MAX_FAILURES,
                   transcript: str | os.PathLike | None = None,
                   reasoner: VisualReasoner | None = None,
                   limits: ReasonerLimits | None = None,
                   shared_outputs: bool | None = None) -> Solution:
    """The problem ``example`` with a VLM method; ``stats['prompting_time_s']`` is the time
    spent waiting for the model, kept apart from planning time. ``shared_outputs`` goes to
    :func:`~coast_z3.refine.solve.solve` (None: its default)."""
    if method not in VLM_METHODS:
        raise CoastZ3Error(f"unknown VLM method {method!r}; available: {', '.join(VLM_METHODS)}")
    problem, index = example.problem, example.name
    record = Transcript(transcript) if transcript else None
    try:
        if record is not None:
            record.write("start", run={"command": "solve", "domain": example.domain,
                                       "problem": index,
                                       "method": method, "planner": planner,
                                       "provider": getattr(provider, "name", None)})
        if method == "vlm-only":
            if provider is None:
                raise ProviderConfigError("vlm-only needs a VLM provider (--provider)")
            return solve_vlm_only(problem, reasoning_context(example), provider, config,
                                  transcript=record, max_time=max_time, seed=seed,
                                  fresh_conversations=False)
        if reasoner is None and provider is not None:
            reasoner = VisualReasoner(provider, reasoning_context(example), config,
                                      transcript=record, limits=limits,
                                      fresh_conversations=method == "no-feedback")
        constraints = None
        if constraints_file is not None:
            loaded = load(problem, seed=seed)
            constraints = load_constraints(constraints_file, loaded.domain,
                                           named_problem(loaded))
            if reasoner is not None:
                reasoner.current = constraints
                reasoner.current_source = Path(constraints_file).read_text(encoding="utf-8")
        elif reasoner is not None:
            reasoner.problem = index
            constraints = reasoner.current or reasoner.infer()
            if constraints is None:
                stats = {"method": method, "planner": planner, "refinement_failures": 0,
                         "planning_time_s": 0.0, "sampling_time_s": 0.0, "planner_calls": 0,
                         "constraints_learned": 0,
                         "status": RefinementStatus.ERROR.json_status,
                         "reason": "the VLM wrote no usable constraints file ("
                                   f"{reasoner.talk.exhausted or 'debug attempts exhausted'})",
                         "prompting_time_s": reasoner.talk.prompting_time_s,
                         "vlm": reasoner.stats}
                return Solution(None, INF, Certificate([], []), stats)
        if reasoner is not None:
            reasoner.problem = index
        before = reasoner.talk.prompting_time_s if reasoner is not None else 0.0
        solution = solve(problem, method="viz-coast", planner=planner, constraints=constraints,
                         max_time=max_time, seed=seed, feedback_size=feedback_size,
                         feedback=reasoner, max_refinement_failures=max_failures,
                         shared_outputs=shared_outputs)
        solution.stats["method"] = method
        if reasoner is not None:
            solution.stats["prompting_time_s"] = reasoner.talk.prompting_time_s
            solution.stats["prompting_time_in_loop_s"] = reasoner.talk.prompting_time_s - before
            solution.stats["vlm"] = reasoner.stats
        return solution
    finally:
        if record is not None:
            record.close()
