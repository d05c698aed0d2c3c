"""A PDDLStream problem in our model: parsed domain and streams, facts over interned objects,
and the optimistic task the planner sees.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import StreamError
from ..pddl.model import (
    And,
    Atom,
    Condition,
    Domain,
    Equal,
    Exists,
    ForAll,
    Imply,
    Not,
    Or,
    Problem,
    TypedName,
)
from ..pddl.parser import parse_domain
from .language import PDDLProblem
from .optimistic import OptimisticFacts, instantiate
from .parser import StreamPDDL, parse_stream_pddl
from .session import Session


@dataclass
class LoadedProblem:
    domain: Domain
    streams: StreamPDDL
    stream_map: dict[str, Any]
    init: frozenset[Atom]
    goal: Condition
    session: Session


def _atom(fact: Sequence[Any], session: Session, parameters: set[str]) -> Atom:
    predicate, *args = fact
    terms = tuple(a.lower() if isinstance(a, str) and a.lower() in parameters
                  else session.intern(a) for a in args)
    return Atom(str(predicate).lower(), terms)


def formula(expression: Any, session: Session, parameters: frozenset[str] = frozenset()
            ) -> Condition:
    """A PDDLStream goal formula (nested tuples over values) as a model condition."""
    if not isinstance(expression, (tuple, list)) or not expression:
        raise StreamError(f"a goal or fact is a tuple like ('On', a, b), got {expression!r}")
    head = str(expression[0]).lower()
    if head == "and":
        return And(tuple(formula(x, session, parameters) for x in expression[1:]))
    if head == "or":
        return Or(tuple(formula(x, session, parameters) for x in expression[1:]))
    if head == "not":
        return Not(formula(expression[1], session, parameters))
    if head == "imply":
        return Imply(formula(expression[1], session, parameters),
                     formula(expression[2], session, parameters))
    if head == "=":
        left, right = (a.lower() if isinstance(a, str) and a.lower() in parameters
                       else session.intern(a) for a in expression[1:3])
        return Equal(left, right)
    if head in ("exists", "forall"):
        names = [p.lower() for p in expression[1]]
        body = formula(expression[2], session, parameters | set(names))
        variables = tuple(TypedName(n) for n in names)
        return Exists(variables, body) if head == "exists" else ForAll(variables, body)
    return _atom(expression, session, set(parameters))


def load(problem: PDDLProblem, seed: int = 0) -> LoadedProblem:
    """Parse the domain and streams, intern the init facts, check the stream map."""
    domain = parse_domain(problem.domain_pddl, "domain.pddl")
    texts = problem.stream_pddl
    if texts is None:
        texts = []
    elif isinstance(texts, str):
        texts = [texts]
    parsed = [parse_stream_pddl(t, f"stream{i}.pddl" if len(texts) > 1 else "stream.pddl")
              for i, t in enumerate(texts)]
    streams = StreamPDDL(parsed[0].name if parsed else "none",
                         tuple(s for p in parsed for s in p.streams),
                         tuple(f for p in parsed for f in p.functions),
                         tuple(x for p in parsed for x in p.predicates),
                         tuple(r for p in parsed for r in p.rules),
                         parsed[0].filename if parsed else None)
    stream_map = streams.check_stream_map(problem.stream_map or {})
    session = Session(seed, problem.constant_map)
    init = frozenset(_atom(f, session, set()) for f in problem.init)
    goal = formula(problem.goal, session)
    return LoadedProblem(domain, streams, stream_map, init, goal, session)


def named_problem(loaded: LoadedProblem) -> Problem:
    """The problem's named objects (its ``constant_map``) as a :class:`Problem` with no facts:
    what a constraints file is checked against, and what ``c.objects()`` lists."""
    constants = {c.name for c in loaded.domain.constants}
    return Problem("named", loaded.domain.name, tuple(
        TypedName(name) for name in loaded.session.named() if name not in constants))


def problem_pddl(loaded: LoadedProblem, name: str = "example") -> str:
    """The problem as PDDL text for people and VLMs: its objects, initial facts and goal,
    with a comment giving the Python value behind each interned object (``; v3 = 13.0``)."""
    from ..pddl.writer import problem_to_pddl

    constants = {c.name for c in loaded.domain.constants}
    named = set(loaded.session.named())
    objects = [o for o in loaded.session.objects()
               if o not in constants and not loaded.session.is_optimistic(o)]
    legend = [f"; {o} = {loaded.session.value(o)!r}" for o in objects if o not in named]
    problem = Problem(name, loaded.domain.name, tuple(TypedName(o) for o in objects),
                      tuple(sorted(loaded.init, key=str)), goal=loaded.goal)
    return "\n".join(legend + [problem_to_pddl(problem)])


def optimistic_problem(loaded: LoadedProblem, max_level: int = 3, copies=None, names=None
                       ) -> tuple[Problem, OptimisticFacts]:
    """The classical problem over the initial facts plus every optimistic certified fact."""
    facts = instantiate(loaded.streams, loaded.init, loaded.session, max_level,
                        copies=copies, names=names)
    objects = tuple(TypedName(name) for name in loaded.session.objects()
                    if name not in {c.name for c in loaded.domain.constants})
    problem = Problem("optimistic", loaded.domain.name, objects,
                      tuple(sorted(facts.facts, key=str)), goal=loaded.goal)
    return problem, facts
