"""One problem as the visual reasoning module sees it, from any domain.

A :class:`ProblemContext` is the problem itself and what a person would show a model about
it: a picture of the scene, the scene in words, the grasp specification. The VLM layer
(:mod:`coast_z3.vlm`) takes one of these and never looks a domain up by name, so a user's
own domain works the same as a bundled one: a registered domain gives it with
``get_domain(name).context(index)``; a domain that is not registered builds it directly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..streams.language import PDDLProblem


@dataclass(frozen=True, slots=True)
class ProblemContext:
    """The picture and the description are functions, called only when the VLM layer builds
    its inputs: a Shelf scene takes a PyBullet world and a second to render, which a run that
    reuses a reasoner's file across problems never needs."""

    problem: PDDLProblem
    render_png: Callable[[], bytes]  # the rendered scene (PNG)
    describe: Callable[[], str]  # the scene's geometry in words
    grasp_specification: str
    #: how transcripts and prompts name it: the domain and the problem (an index or a name)
    domain: str = "problem"
    name: int | str = 0

