"""The five inputs of the visual reasoning module for one domain, from one example problem.

PDDL domain and example problem, the rendered image of the example scene, the text
geometric description, the grasp specification, and a structural example of a compliant
constraints file (a different domain's, to show the API, never the answer). Also what the
sandbox checks a written file against: the parsed domain and the problem's named objects.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..domains.registry import get_domain
from ..pddl.model import Domain, Problem
from ..streams.problem import load, named_problem, problem_pddl
from .base import Image
from .prompts import template


@dataclass(frozen=True, slots=True)
class ReasoningContext:
    domain_name: str
    problem_index: int
    domain_pddl: str
    problem_pddl: str
    image: Image
    description: str
    grasp_specification: str
    example_constraints: str
    domain: Domain = field(compare=False, repr=False)
    objects: Problem | None = field(default=None, compare=False, repr=False)


def context_for(domain_name: str, index: int = 0) -> ReasoningContext:
    """The inputs for bundled domain ``domain_name``, with problem ``index`` as the example."""
    bundled = get_domain(domain_name)
    bundled.check_index(index)
    problem = bundled.problem(index)
    loaded = load(problem)
    return ReasoningContext(
        domain_name, index, problem.domain_pddl.strip(), problem_pddl(loaded, f"problem-{index}"),
        Image(bundled.render_png(index)), bundled.describe(index), bundled.grasp_specification,
        template("example_constraints").strip(), loaded.domain, named_problem(loaded))
