"""The visual reasoner's loop on the toy domain with the scripted provider: the two-step
flow, each feedback path changing the constraints and the next plan, the caps, replay, and the
no-feedback ablation."""

from __future__ import annotations

import pytest

from coast_z3.domains import toy
from coast_z3.domains.registry import get_domain
from coast_z3.refine.solve import solve
from coast_z3.vlm.base import Message
from coast_z3.vlm.context import context_for
from coast_z3.vlm.reasoner import ReasonerLimits, VisualReasoner
from coast_z3.vlm.scripted import ReplayProvider, ScriptedProvider
from coast_z3.vlm.transcript import Transcript, read_transcript

ANALYSIS = "Placing red in the goal region fails while b1 is there: move b1 first."
GOOD = f"Here it is:\n```python\n{toy.REFERENCE_CONSTRAINTS}```\n"
TYPO = '''```python
def constraints(c):
    c.never(c.fact("on", "red", "goal"))
```'''
TOO_STRONG = '''```python
def constraints(c):
    c.never(c.fact("in", "red", "goal"), reason="keep red out", id="no-red-in-goal")
```'''
USELESS = '''```python
def constraints(c):
    c.never(c.fact("holding", "red") & c.fact("holding", "b1"), id="one-hand")
```'''
FOREIGN_OBJECT = '''```python
def constraints(c):
    c.forbid(c.action("pick", "b6"), id="leave-b6")
```'''


@pytest.fixture(scope="module")
def context():
    return context_for("toy", 0)


def _last_user(provider: ScriptedProvider, index: int = -1) -> Message:
    return provider.calls[index][1][-1]


def test_two_step_flow_writes_a_file_the_planner_uses(context, tmp_path):
    provider = ScriptedProvider([ANALYSIS, GOOD])
    reasoner = VisualReasoner(provider, context, out_dir=tmp_path)
    constraints = reasoner.infer()
    assert constraints.ids() == ["goal-occupied"]
    system, first = provider.calls[0]
    assert "refinement failure" in system
    assert first[0].images == (context.image,)  # the image really is in the first request
    assert "(define (domain toy-line)" in first[0].text and "Step 1 of 2" in first[0].text
    assert "Geometry of the example scene" in first[0].text and "b1: centre 13.000" in first[0].text
    second = provider.calls[1][1]
    assert [m.role for m in second] == ["user", "assistant", "user"]  # same conversation
    assert "c.forbid(" in second[-1].text and "Kitchen drawers" in second[-1].text
    assert (tmp_path / "constraints_v1.py").read_text() == toy.REFERENCE_CONSTRAINTS
    solution = solve(toy.benchmark_problem(3), method="viz-coast", constraints=constraints,
                     feedback=reasoner)
    assert solution.plan is not None and solution.stats["refinement_failures"] == 0
    unconstrained = solve(toy.benchmark_problem(3), method="incremental")
    assert unconstrained.stats["refinement_failures"] > 0  # the file is what made the difference


def test_debug_turn_quotes_the_error_and_its_line(context):
    provider = ScriptedProvider([ANALYSIS, TYPO, GOOD])
    reasoner = VisualReasoner(provider, context)
    assert reasoner.infer().ids() == ["goal-occupied"]
    debug = _last_user(provider).text
    assert "unknown predicate 'on'" in debug and "<constraints v1>:2" in debug
    assert 'Line 2 of the file is:\n    c.never(c.fact("on", "red", "goal"))' in debug
    assert [v.accepted for v in reasoner.versions] == [False, True]
    assert reasoner.stats["prompts_by_stage"]["debug"] == 1


def test_a_reply_without_code_gets_asked_again(context):
    provider = ScriptedProvider([ANALYSIS, "I would forbid placing red.", GOOD])
    assert VisualReasoner(provider, context).infer().ids() == ["goal-occupied"]
    assert "could not find a constraints file" in _last_user(provider).text


def test_debugging_stops_at_the_cap(context):
    provider = ScriptedProvider([ANALYSIS] + [TYPO] * 3)
    reasoner = VisualReasoner(provider, context, limits=ReasonerLimits(debug_attempts=2))
    assert reasoner.infer() is None
    assert len(provider.calls) == 4 and len(reasoner.versions) == 3


def test_relax_quotes_the_unsat_core_and_the_next_plan_exists(context):
    provider = ScriptedProvider([ANALYSIS, TOO_STRONG, GOOD])
    reasoner = VisualReasoner(provider, context)
    first = reasoner.infer()
    solution = solve(toy.benchmark_problem(0), method="viz-coast", constraints=first,
                     feedback=reasoner, max_time=60)
    relax = _last_user(provider).text
    assert "finds no plan" in relax and "no-red-in-goal" in relax
    assert 'c.never(c.fact("in", "red", "goal"), reason="keep red out"' in relax  # its line
    assert solution.plan is not None
    assert solution.stats["relaxations"] == 1
    assert reasoner.current.ids() == ["goal-occupied"]


def test_k_failures_trigger_a_revision_that_changes_the_plan(context):
    provider = ScriptedProvider([ANALYSIS, USELESS, GOOD])
    reasoner = VisualReasoner(provider, context)
    first = reasoner.infer()
    solution = solve(toy.benchmark_problem(0), method="viz-coast", constraints=first,
                     feedback=reasoner, feedback_size=1)
    revise = _last_user(provider).text
    assert "failed to refine" in revise and "stream test-cfree produced no output" in revise
    assert "failed at step 1: (place red" in revise and "(atpose b1" in revise
    assert solution.plan is not None
    assert solution.stats["revisions"] == 1 and solution.stats["refinement_failures"] == 1
    assert [a.name for a in solution.plan][:2] == ["pick", "place"]
    assert solution.plan[0].args[0] == "b1"  # the revised file moves the blocker first


def test_repair_when_the_planner_cannot_apply_the_file(context):
    big = context_for("toy", 29)  # b6 exists there, not in problem 0
    provider = ScriptedProvider([ANALYSIS, FOREIGN_OBJECT, GOOD])
    reasoner = VisualReasoner(provider, big)
    first = reasoner.infer()
    solution = solve(toy.benchmark_problem(0), method="viz-coast", constraints=first,
                     feedback=reasoner)
    assert "unknown object 'b6'" in _last_user(provider).text
    assert solution.plan is not None and solution.stats["repairs"] == 1


def test_prompt_cap_is_reported(context):
    provider = ScriptedProvider([ANALYSIS, TYPO, TYPO])
    reasoner = VisualReasoner(provider, context, limits=ReasonerLimits(max_prompts=3))
    assert reasoner.infer() is None
    assert reasoner.stats["budget_exhausted"] == "prompt limit of 3 reached"


def test_no_feedback_ablation_starts_a_fresh_conversation(context):
    provider = ScriptedProvider([ANALYSIS, USELESS, ANALYSIS, GOOD])
    reasoner = VisualReasoner(provider, context, fresh_conversations=True)
    first = reasoner.infer()
    solution = solve(toy.benchmark_problem(0), method="viz-coast", constraints=first,
                     feedback=reasoner, feedback_size=1)
    restart = provider.calls[2][1]
    assert len(restart) == 1 and "Step 1 of 2" in restart[0].text  # no failure content
    assert solution.plan is not None and reasoner.conversations == 2


def test_replay_reproduces_a_recorded_run(context, tmp_path):
    path = tmp_path / "run.jsonl"
    with Transcript(path) as transcript:
        reasoner = VisualReasoner(ScriptedProvider([ANALYSIS, TYPO, GOOD]), context,
                                  transcript=transcript)
        recorded = reasoner.infer()
    kinds = [r["kind"] for r in read_transcript(path)]
    assert kinds.count("request") == 3 and kinds.count("constraints") == 2
    again = VisualReasoner(ReplayProvider(path), context).infer()
    assert again.to_dict() == recorded.to_dict()
    other = context_for("toy", 5)  # a different scene: the requests differ, replay refuses
    with pytest.raises(Exception, match="diverged"):
        VisualReasoner(ReplayProvider(path), other).infer()


def test_constraints_persist_across_problems_of_a_domain():
    from coast_z3.vlm.run import solve_with_vlm

    provider = ScriptedProvider([ANALYSIS, GOOD])
    reasoner = VisualReasoner(provider, context_for("toy", 0))
    for index in (0, 5, 10):
        solution = solve_with_vlm(get_domain("toy").context(index), "viz-coast", provider,
                                  reasoner=reasoner)
        assert solution.plan is not None and solution.stats["refinement_failures"] == 0
    assert len(provider.calls) == 2  # prompted once, on the first problem
