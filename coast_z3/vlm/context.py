"""The five inputs of the visual reasoning module for one domain, from one example problem.

PDDL domain and example problem, the rendered image of the example scene, the text
geometric description, the grasp specification, and a structural example of a compliant
constraints file (a different domain's, to show the API, never the answer). Also what the
sandbox checks a written file against: the parsed domain and the problem's named objects.

They are built from a :class:`~coast_z3.domains.context.ProblemContext`, which any domain can
give (a registered one with ``get_domain(name).context(index)``, a user's own directly), so
nothing here depends on which domains are bundled.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..domains.context import ProblemContext
from ..pddl.model import Domain, Problem
from ..streams.problem import load, named_problem, problem_pddl
from .base import Image
from .prompts import template


@dataclass(frozen=True, slots=True)
class ReasoningContext:
    domain_name: str
    problem_index: int | str  # the example problem's index (or name) in its domain
    domain_pddl: str
    problem_pddl: str
    image: Image
    description: str
    grasp_specification: str
    example_constraints: str
    domain: Domain = field(compare=False, repr=False)
    objects: Problem | None = field(default=None, compare=False, repr=False)


def reasoning_context(example: ProblemContext) -> ReasoningContext:
    """The inputs with ``example`` as the example problem."""
    loaded = load(example.problem)
    return ReasoningContext(
        example.domain, example.name, example.problem.domain_pddl.strip(),
        problem_pddl(loaded, f"problem-{example.name}"), Image(example.render_png()),
        example.describe(), example.grasp_specification,
        template("example_constraints").strip(), loaded.domain, named_problem(loaded))


def context_for(domain_name: str, index: int = 0) -> ReasoningContext:
    """The inputs for registered domain ``domain_name``, with problem ``index`` as the
    example (a shorthand for ``reasoning_context(get_domain(name).context(index))``)."""
    from ..domains.registry import get_domain

    return reasoning_context(get_domain(domain_name).context(index))
