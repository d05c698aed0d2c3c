"""A PDDLStream problem in our model: parsed domain and streams, facts over interned objects,
and the optimistic task the planner sees.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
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
    FunctionTerm,
    Imply,
    Not,
    Or,
    Problem,
    TypedName,
    effect_atoms,
)
from ..pddl.parser import parse_domain
from .language import PDDLProblem
from .optimistic import OptimisticFacts, instantiate
from .parser import RuleDecl, StreamDecl, StreamPDDL, parse_stream_pddl
from .session import Session

LOG = logging.getLogger(__name__)
TOTAL_COST = "total-cost"


@dataclass
class LoadedProblem:
    domain: Domain
    streams: StreamPDDL
    stream_map: dict[str, Any]
    init: frozenset[Atom]
    goal: Condition
    session: Session
    #: numeric init values, ``Equal(('Cost',), 1.0)``: function term over objects -> value
    numeric: dict[FunctionTerm, float] = field(default_factory=dict)
    #: PDDLStream's ``stream_info`` (stream name -> ``StreamInfo``): its ``p_success`` and
    #: ``overhead`` are the priors of the stream plan's order
    stream_info: dict[str, Any] = field(default_factory=dict)
    #: streams whose optimistic outputs are shared by their instances where the loop asks
    #: for it (PDDLStream's default; :func:`coast_z3.streams.optimistic.instantiate`), each
    #: with the inputs the shared objects still depend on (``PartialInputs(inputs=...)``)
    shared_outputs: dict[str, tuple[str, ...]] = field(default_factory=dict)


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


NEGATED = "not-"  # the prefix of the test stream that stands for an external predicate


def _map_condition(cond: Condition, fn) -> Condition:
    """``cond`` with every atom replaced by ``fn(atom)``."""
    if isinstance(cond, Atom):
        return fn(cond)
    if isinstance(cond, Not):
        return Not(_map_condition(cond.operand, fn))
    if isinstance(cond, (And, Or)):
        return type(cond)(tuple(_map_condition(c, fn) for c in cond.operands))
    if isinstance(cond, Imply):
        return Imply(_map_condition(cond.antecedent, fn), _map_condition(cond.consequent, fn))
    if isinstance(cond, (Exists, ForAll)):
        return type(cond)(cond.variables, _map_condition(cond.body, fn))
    return cond


def _map_effect(effect, fn):
    from ..pddl.model import AndEffect, ForAllEffect, When

    if isinstance(effect, AndEffect):
        return AndEffect(tuple(_map_effect(e, fn) for e in effect.effects))
    if isinstance(effect, When):
        return When(_map_condition(effect.condition, fn), _map_effect(effect.effect, fn))
    if isinstance(effect, ForAllEffect):
        return ForAllEffect(effect.variables, _map_effect(effect.effect, fn))
    return effect


def externalize_predicates(domain: Domain, streams: StreamPDDL, stream_map: dict[str, Any]
                           ) -> tuple[Domain, StreamPDDL, dict[str, Any]]:
    """PDDLStream's external ``:predicate``s as negated test streams.

    An external predicate (a collision check, say) is evaluated lazily on real values and
    assumed false while planning optimistically. That is exactly a test stream of its
    negation used negated: every ``(P args)`` in the domain becomes ``(not (not-P args))``,
    the test stream ``not-P`` (P's domain, certifying ``(not-P args)``) runs ``not P(...)``,
    and the plan relies on the ``not-P`` facts it needs, found and checked like any test."""
    if not streams.predicates:
        return domain, streams, stream_map
    from dataclasses import replace

    from ..pddl.model import Predicate
    from .generator import from_test

    declared = {p.name for p in domain.predicates}
    names = {}
    for external in streams.predicates:
        name = NEGATED + external.name
        if external.name not in declared:
            raise StreamError(f"external predicate {external.name!r} is not declared in the "
                              "domain's :predicates", filename=streams.filename,
                              line=external.line)
        if name in declared:
            raise StreamError(f"the domain already has a predicate {name!r}, the name the "
                              f"negation of {external.name!r} needs", filename=streams.filename,
                              line=external.line)
        names[external.name] = name

    def swap(atom: Atom) -> Condition:
        name = names.get(atom.predicate)
        return atom if name is None else Not(Atom(name, atom.args))

    new_domain = replace(
        domain,
        predicates=domain.predicates + tuple(
            Predicate(names[e.name], tuple(TypedName(v) for v in e.parameters))
            for e in streams.predicates),
        actions=tuple(replace(a, precondition=_map_condition(a.precondition, swap),
                              effect=_map_effect(a.effect, swap)) for a in domain.actions),
        axioms=tuple(replace(x, condition=_map_condition(x.condition, swap))
                     for x in domain.axioms))
    tests = tuple(StreamDecl(names[e.name], e.parameters, e.domain, (),
                             (Atom(names[e.name], e.parameters),), (), e.line)
                  for e in streams.predicates)
    new_map = dict(stream_map)
    for external in streams.predicates:
        check = stream_map[external.name]
        new_map[names[external.name]] = from_test(lambda *a, _f=check: not _f(*a))
    return new_domain, replace(streams, streams=streams.streams + tests, predicates=()), new_map


#: the prefix of a stream-certified fact whose stream's domain reads a fluent (see below)
EXOGENOUS = "exo-"


def exogenous_axioms(domain: Domain, streams: StreamPDDL, init: Sequence[Atom] = ()
                     ) -> tuple[Domain, StreamPDDL]:
    """Streams whose ``:domain`` reads a fluent, as PDDLStream's exogenous axioms.

    A stream's domain normally holds of static facts; one such as ``inv-kin`` over ``(Pose
    ?p) (Observable ?p)``, where an action makes ``Observable`` true, can only be instantiated
    once the plan has made it true. PDDLStream compiles it into an axiom, and so do we: the
    stream is instantiated on its static domain atoms, each certified fact ``(Kin ?q ?p)``
    becomes ``(exo-Kin ?q ?p)``, and ``Kin`` becomes a derived predicate, ``(Kin ?q ?p)`` when
    ``(exo-Kin ?q ?p)`` and the fluent domain atoms hold. A certified predicate that is also
    in the initial facts, an action's effect or another stream's certified facts stays as
    it was (it cannot be derived: it holds of the optimistic output whatever the fluents)."""
    from dataclasses import replace

    from ..pddl.model import And, Axiom, Predicate

    fluent = {atom.predicate for a in domain.actions for atom, _ in effect_atoms(a.effect)}
    derived = {x.name for x in domain.axioms}
    readers = [s for s in streams.streams if any(a.predicate in fluent for a in s.domain)]
    if not readers:
        return domain, streams
    in_init = {a.predicate for a in init}
    certified_by: dict[str, list[str]] = {}
    for stream in streams.streams:
        for a in stream.certified:
            certified_by.setdefault(a.predicate, []).append(stream.name)
    for rule in streams.rules:
        for a in rule.certified:
            certified_by.setdefault(a.predicate, []).append(":rule")

    def derivable(stream: StreamDecl, atom: Atom) -> bool:
        variables = [a for a in atom.args if a.startswith("?")]
        return (atom.predicate not in fluent | in_init | derived
                and certified_by.get(atom.predicate) == [stream.name]
                and len(set(variables)) == len(atom.args))

    compiled = [s for s in readers if any(derivable(s, a) for a in s.certified)]
    if not compiled:
        return domain, streams
    declared = {p.name: p for p in domain.predicates}
    predicates = list(domain.predicates)
    axioms = list(domain.axioms)
    renamed: dict[str, StreamDecl] = {}
    for stream in compiled:
        static = tuple(a for a in stream.domain if a.predicate not in fluent)
        reads = tuple(a for a in stream.domain if a.predicate in fluent)
        certified = []
        for atom in stream.certified:
            if not derivable(stream, atom):
                # also a basic fact elsewhere (a new object's type, say): it stays as it
                # is, true of the optimistic output whatever the fluents
                certified.append(atom)
                continue
            name = EXOGENOUS + atom.predicate
            certified.append(Atom(name, atom.args))
            if name not in declared:
                declared[name] = Predicate(name, tuple(TypedName(f"?x{i}")
                                                       for i in range(len(atom.args))))
                predicates.append(declared[name])
            # its axiom: the certified fact and the fluents the stream's domain reads
            axioms.append(Axiom(atom.predicate, tuple(TypedName(v) for v in atom.args),
                                And((Atom(name, atom.args), *reads))))
        renamed[stream.name] = replace(stream, domain=static, certified=tuple(certified))
    LOG.info("streams reading fluents compiled into axioms: %s", ", ".join(renamed))
    requirements = tuple(dict.fromkeys(domain.requirements + (":derived-predicates",)))
    new_domain = replace(domain, requirements=requirements, predicates=tuple(predicates),
                         axioms=tuple(axioms))
    return new_domain, replace(streams, streams=tuple(renamed.get(s.name, s)
                                                      for s in streams.streams))


def _numeric(fact: Sequence[Any], session: Session) -> tuple[FunctionTerm, float] | None:
    """``('=', (function, args...), value)`` as a function value (None for a fact that is not
    one). PDDLStream reads these as function values, never as objects or atoms."""
    if not (isinstance(fact, (tuple, list)) and len(fact) == 3 and fact[0] == "="):
        return None
    head, value = fact[1], fact[2]
    if not isinstance(head, (tuple, list)) or not head:
        raise StreamError(f"a numeric init fact is ('=', (function, arg...), value), got "
                          f"{tuple(fact)!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise StreamError(f"the value of {tuple(head)!r} in init is not a number: "
                          f"{value!r}") from None
    name = str(head[0]).lower()
    return FunctionTerm(name, tuple(session.intern(a) for a in head[1:])), number


def _debug_stream_map(mode: str, streams: StreamPDDL, info: dict[str, Any]) -> dict[str, Any]:
    """PDDLStream's ``stream_map=DEBUG`` / ``SHARED_DEBUG``: no user function is called;
    each stream yields one tuple of placeholder values (fresh per instance, or one per
    stream output with ``SHARED_DEBUG``), tests hold, functions take their ``opt_fn`` value
    (1 without one) and external predicates are false (the optimistic assumption)."""
    from .generator import from_fn

    shared: dict[tuple[str, str], Any] = {}

    def placeholder(stream: str, output: str, inputs: tuple) -> Any:
        if mode == "shared_debug":
            return shared.setdefault((stream, output), _Placeholder(stream, output, None))
        return _Placeholder(stream, output, inputs)

    mapping: dict[str, Any] = {}
    for decl in streams.streams:
        mapping[decl.name] = from_fn(
            lambda *a, _d=decl, **k: tuple(placeholder(_d.name, o, a) for o in _d.outputs))
    for function in streams.functions:
        opt = getattr(info.get(function.name), "opt_fn", None)
        mapping[function.name] = opt if callable(opt) else (lambda *a, **k: 1.0)
    for predicate in streams.predicates:
        mapping[predicate.name] = lambda *a, **k: False
    return mapping


class _Placeholder:
    """A debug stream's output value: stands for what the stream would produce."""

    __slots__ = ("inputs", "output", "stream")

    def __init__(self, stream: str, output: str, inputs: tuple | None) -> None:
        self.stream, self.output, self.inputs = stream, output, inputs

    def __repr__(self) -> str:
        return f"{'&' if self.inputs is None else '@'}{self.output.lstrip('?')}"


def shared_output_streams(streams: StreamPDDL, stream_info: dict[str, Any]
                          ) -> dict[str, tuple[str, ...]]:
    """PDDLStream's optimistic outputs: shared by a stream's instances (its default
    ``StreamInfo(opt_gen_fn=PartialInputs())``) unless the stream's info asks for
    ``PartialInputs(unique=True)``; ``PartialInputs(inputs="?a ?b")`` shares them only
    among instances with the same values of those inputs."""
    shared: dict[str, tuple[str, ...]] = {}
    for stream in streams.streams:
        if not stream.outputs:
            continue
        info = stream_info.get(stream.name)
        opt = getattr(info, "opt_gen_fn", None)
        if opt is not None and getattr(opt, "unique", False):
            continue
        selected = tuple(str(getattr(opt, "inputs", "") or "").lower().split())
        unknown = [v for v in selected if v not in stream.inputs]
        if unknown:
            raise StreamError(f"stream {stream.name}: PartialInputs(inputs=...) names "
                              f"{', '.join(unknown)}, which are not among its inputs "
                              f"({' '.join(stream.inputs)})")
        shared[stream.name] = selected
    return shared


def load(problem: PDDLProblem, seed: int = 0, stream_info: dict[str, Any] | None = None,
         shared_outputs: bool = False) -> LoadedProblem:
    """Parse the domain and streams, intern the init facts, check the stream map.
    ``shared_outputs``: PDDLStream's shared optimistic outputs (:func:`shared_output_streams`)
    for the loops that can plan with them.

    As PDDLStream does: numeric init facts become function values; init facts over
    predicates neither the domain nor a stream mentions, and ``stream_map`` entries for
    undeclared streams, are logged as warnings and ignored."""
    domain = parse_domain(problem.domain_pddl,
                          getattr(problem.domain_pddl, "filename", "domain.pddl"))
    texts = problem.stream_pddl
    if texts is None:
        texts = []
    elif isinstance(texts, str):
        texts = [texts]
    parsed = [parse_stream_pddl(t, getattr(t, "filename", None)
                                or (f"stream{i}.pddl" if len(texts) > 1 else "stream.pddl"))
              for i, t in enumerate(texts)]
    streams = StreamPDDL(parsed[0].name if parsed else "none",
                         tuple(s for p in parsed for s in p.streams),
                         tuple(f for p in parsed for f in p.functions),
                         tuple(x for p in parsed for x in p.predicates),
                         tuple(r for p in parsed for r in p.rules),
                         parsed[0].filename if parsed else None)
    raw_map = problem.stream_map
    if isinstance(raw_map, str):
        from .info import DEBUG_MODES

        if raw_map not in DEBUG_MODES:
            raise StreamError(f"stream_map is a dict or one of {', '.join(DEBUG_MODES)}, "
                              f"got {raw_map!r}")
        raw_map = _debug_stream_map(raw_map, streams, stream_info or {})
    stream_map = streams.check_stream_map(raw_map or {})
    domain, streams, stream_map = externalize_predicates(domain, streams, stream_map)
    session = Session(seed, problem.constant_map)
    numeric: dict[FunctionTerm, float] = {}
    facts = []
    for fact in problem.init:
        value = _numeric(fact, session)
        if value is None:
            facts.append(_atom(fact, session, set()))
        elif value[0].name != TOTAL_COST:  # (total-cost) starts at 0 whatever init says
            numeric[value[0]] = value[1]
    declared: tuple[StreamDecl | RuleDecl, ...] = (*streams.streams, *streams.rules)
    known = {p.name for p in domain.predicates} | {
        a.predicate for s in declared for a in (*s.domain, *s.certified)}
    unknown = sorted({a.predicate for a in facts} - known)
    if unknown:
        LOG.warning("init facts over predicates the domain does not declare are ignored: %s",
                    ", ".join(unknown))
        facts = [a for a in facts if a.predicate in known]
    domain, streams = exogenous_axioms(domain, streams, facts)
    init = frozenset(facts)
    goal = formula(problem.goal, session)
    return LoadedProblem(domain, streams, stream_map, init, goal, session, numeric,
                         dict(stream_info or {}),
                         shared_output_streams(streams, stream_info or {}) if shared_outputs
                         else {})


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


def optimistic_problem(loaded: LoadedProblem, max_level: int = 3, copies=None, names=None,
                       exclude: frozenset[Atom] = frozenset(),
                       refined: frozenset[tuple[str, tuple[str, ...]]] | None = None
                       ) -> tuple[Problem, OptimisticFacts]:
    """The classical problem over the initial facts plus every optimistic certified fact
    (but the ``exclude``d ones: tests known to be false on real values). ``refined``: the
    problem's streams with shared outputs (``loaded.shared_outputs``) share them but in these
    instances; None: every instance has its own."""
    shared = loaded.shared_outputs if refined is not None else {}
    facts = instantiate(loaded.streams, loaded.init, loaded.session, max_level,
                        copies=copies, names=names, exclude=exclude, shared=shared,
                        refined=refined or frozenset())
    objects = tuple(TypedName(name) for name in loaded.session.objects()
                    if name not in {c.name for c in loaded.domain.constants})
    declared = {p.name for p in loaded.domain.predicates}  # stream-only facts stay out
    problem = Problem("optimistic", loaded.domain.name, objects,
                      tuple(sorted((f for f in facts.facts if f.predicate in declared),
                                   key=str)), goal=loaded.goal)
    return problem, facts
