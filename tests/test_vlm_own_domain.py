"""The VLM layer on a domain of the test's own: it takes a problem context, never a bundled
domain's name, so a user's domain (registered or not) gets inference and viz-coast too."""

from __future__ import annotations

from io import BytesIO

import pytest
from PIL import Image as PILImage

from coast_z3.domains import registry
from coast_z3.domains.context import ProblemContext
from coast_z3.domains.registry import BundledDomain, get_domain, register_domain
from coast_z3.streams import from_gen_fn
from coast_z3.streams.language import Or, PDDLProblem
from coast_z3.vlm.base import Image, VLMConfig
from coast_z3.vlm.run import infer_constraints, solve_with_vlm
from coast_z3.vlm.scripted import ScriptedProvider

DOMAIN = """(define (domain slots) (:requirements :strips)
  (:predicates (Item ?i) (Slot ?s) (Spot ?i ?p) (Fits ?i ?p ?s) (Placed ?i ?s) (Free ?i))
  (:action put :parameters (?i ?p ?s)
    :precondition (and (Free ?i) (Fits ?i ?p ?s))
    :effect (and (Placed ?i ?s) (not (Free ?i)))))"""
STREAMS = """(define (stream slots)
  (:stream find-spot :inputs (?i ?s) :domain (and (Item ?i) (Slot ?s))
    :outputs (?p) :certified (and (Spot ?i ?p) (Fits ?i ?p ?s))))"""
SLOTS = {"small": (0.0, 0.5), "large": (1.0, 3.0)}  # the box is 1 wide
FILE = '''```python
def constraints(c):
    c.forbid(c.action("put", "box", "?p", "small"), reason="the box is wider than the small "
             "slot", id="small-too-narrow")
```'''


def find_spot(item, slot):
    low, high = slot
    while True:
        yield ((low + high) / 2,) if high - low >= 1.0 else None


def problem(index: int) -> PDDLProblem:
    del index
    init = [("Item", "box"), ("Free", "box"), ("Slot", SLOTS["small"]),
            ("Slot", SLOTS["large"])]
    return PDDLProblem(DOMAIN, {"box": "box", **SLOTS}, STREAMS,
                       {"find-spot": from_gen_fn(find_spot)}, init,
                       Or(("Placed", "box", SLOTS["small"]), ("Placed", "box", SLOTS["large"])))


RENDERS: list[int] = []


def render(index: int) -> bytes:
    RENDERS.append(index)
    return png(index)


def png(index: int) -> bytes:
    del index
    out = BytesIO()
    PILImage.new("RGB", (8, 4), (200, 40, 40)).save(out, format="PNG")
    return out.getvalue()


def describe(index: int) -> str:
    del index
    return "slot small spans 0.0-0.5, slot large 1.0-3.0; the box is 1.0 wide"


def test_infer_and_viz_coast_on_a_registered_domain_of_our_own(tmp_path, monkeypatch):
    monkeypatch.setattr(registry, "_FACTORIES", dict(registry._FACTORIES))
    register_domain("slots", lambda: BundledDomain(
        "slots", "a box into one of two slots", 1, problem, render, describe,
        "grasp the box from above", reference_constraints=""))
    RENDERS.clear()
    example = get_domain("slots").context(0)
    assert RENDERS == []  # rendered only when a reasoner needs the picture
    provider = ScriptedProvider(["The small slot is narrower than the box.", FILE])
    inferred = infer_constraints(example, provider, VLMConfig(), out=tmp_path / "slots.py")
    assert inferred.constraints.ids() == ["small-too-narrow"]
    first = provider.calls[0][1][0]
    assert "(define (domain slots)" in first.text and "slot small spans" in first.text
    assert first.images == (Image(png(0)),)  # our picture, not a bundled domain's
    solution = solve_with_vlm(example, "viz-coast", None, constraints_file=inferred.out,
                              max_time=60)
    assert solution.plan is not None, solution.stats["reason"]
    assert solution.stats["refinement_failures"] == 0
    assert solution.plan[0].args[2] == SLOTS["large"]
    assert RENDERS == [0]  # the file was given: no second picture


def test_an_unregistered_domain_gives_its_context_directly():
    example = ProblemContext(problem(0), lambda: png(0), lambda: describe(0), "from above",
                             "slots", "only")
    provider = ScriptedProvider(["analysis", FILE])
    solution = solve_with_vlm(example, "viz-coast", provider, max_time=60)
    assert solution.plan is not None and solution.stats["refinement_failures"] == 0
    assert solution.stats["vlm"]["accepted_versions"] == 1
    with pytest.raises(Exception, match="unknown domain"):
        get_domain("slots")  # nothing was registered
