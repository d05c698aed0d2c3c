"""PDDLStream's *incremental* algorithm: evaluate streams on real values first, plan after.

Every other strategy here plans first, on optimistic objects, and samples what a plan needs.
This one is the other classic (Garrett et al., PDDLStream, "incremental"): in each round it
calls every stream instance whose domain facts hold over the real facts known so far (once
more for a generator: one new sample per instance and round; a test once), adds the
certified facts with the new values as objects, and asks the task planner for a plan over
real facts only. A plan is a solution as it stands: nothing is left to sample. It is the
method for problems where a plan needs a *chain* of samples that only a test links (a
roadmap: ``sample-region`` then ``connect``, PDDLStream's ``motion`` example; chains of
sampled modes): plan-first methods must guess the whole chain at once, and each wrong guess
is a refinement failure, while here the chain grows one round at a time until the planner
finds a path through it. It pays with a task that grows with every sample, so it suits
small stream fan-outs.

Fluent streams (``:fluents``) need a state and so cannot be evaluated before planning; a
problem with one is refused (:class:`~coast_z3.errors.OptionError`), as PDDLStream's
incremental algorithm refuses it.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Iterator

from ..errors import OptionError
from ..pddl.ground import ground
from ..pddl.model import Atom, Problem, TypedName, bind_terms
from ..streams.language import Action
from ..streams.optimistic import is_rule, join_domain, join_domain_from, rule_streams
from ..streams.parser import StreamDecl
from .cost import plan_cost
from .refinement import PlanRefinement
from .result import LoopStats, RefinementStatus
from .runner import LOG, Outcome, RefinementRun, plan_text


class Exhaustive:
    """The strategy (see the module docstring). ``max_cost``: a plan dearer than this is not
    a solution yet (PDDLStream's ``PlanConstraints(max_cost=)``); the rounds go on, as more
    samples may give a cheaper path."""

    name = "exhaustive"

    def __init__(self, max_cost: float = math.inf) -> None:
        self.max_cost = max_cost
        self.rounds = 0

    def prepare(self, run: RefinementRun) -> None:
        fluent = [s.name for s in run.loaded.streams.streams if s.fluents]
        if fluent:
            raise OptionError(f"method 'exhaustive' evaluates streams before planning and "
                              f"cannot call the fluent stream(s) {', '.join(fluent)}; use "
                              "incremental, viz-coast or coast")
        run.start_planner()

    def run(self, run: RefinementRun) -> Outcome:
        loaded = run.loaded
        facts: set[Atom] = set(loaded.init)
        index: dict[str, list[tuple[str, ...]]] = defaultdict(list)
        for atom in sorted(facts, key=str):
            index[atom.predicate].append(atom.args)
        drawn: dict[tuple[str, tuple[str, ...]], int] = {}  # outputs taken per instance
        done: set[tuple[str, tuple[str, ...]]] = set()  # instances with nothing more to give
        declared = {p.name for p in loaded.domain.predicates}
        constants = {c.name for c in loaded.domain.constants}
        instances = _Instances(loaded.streams.streams + rule_streams(loaded.streams))
        instances.grow(index, None)
        while True:
            if run.out_of_time():
                return run.timeout()
            outcome = self._plan(run, facts, declared, constants)
            if outcome is not None:
                return outcome
            new = self._round(run, instances.known, facts, drawn, done)
            for fact in new:
                index[fact.predicate].append(fact.args)
            if not instances.grow(index, new, run.out_of_time):
                return run.timeout()
            self.rounds += 1
            LOG.info("round %d: %d new fact(s), %d fact(s) known, %d stream instance(s)",
                     self.rounds, len(new), len(facts), len(instances.known))
            if not new and all(_key(s, i) in done for s, i in instances.known):
                return Outcome(RefinementStatus.UNSOLVABLE,
                               f"no plan over the {len(facts)} known facts, and every stream "
                               "instance has given all it can")

    def _plan(self, run: RefinementRun, facts: set[Atom], declared: set[str],
              constants: set[str]) -> Outcome | None:
        """A plan over the real facts known now: the outcome when it ends the run (solved,
        or the planner timed out or failed), else None (no plan yet: sample more)."""
        loaded = run.loaded
        objects = tuple(TypedName(o) for o in loaded.session.objects()
                        if o not in constants and not loaded.session.is_optimistic(o))
        problem = Problem("exhaustive", loaded.domain.name, objects,
                          tuple(sorted((f for f in facts if f.predicate in declared), key=str)),
                          goal=loaded.goal)
        with run.clock.phase("grounding"):
            task = ground(loaded.domain, problem, deadline=run.deadline)
        with run.clock.phase("planning"):
            planned = run.task_planner.solve(task, None, deadline=run.deadline)
        run.planner_calls += 1
        if planned.plan is None:
            word = planned.status.json_status
            if word in ("timeout", "error"):
                status = (RefinementStatus.TIMEOUT if word == "timeout"
                          else RefinementStatus.ERROR)
                return Outcome(status, f"planner: {planned.reason}")
            return None
        symbolic = [(a.name, a.args) for a in planned.plan]
        refined = [Action(name, tuple(loaded.session.value(x) for x in args))
                   for name, args in symbolic]
        cost = plan_cost(loaded, refined)
        LOG.info("round %d plan (cost %g): %s", self.rounds, cost, plan_text(symbolic))
        if cost > self.max_cost:
            return None
        preimage = [(f.predicate, *(loaded.session.value(x) for x in f.args))
                    for f in sorted(facts - set(loaded.init), key=str)]
        return Outcome(RefinementStatus.SOLVED,
                       f"plan of {len(symbolic)} action(s) over real facts after "
                       f"{self.rounds} round(s) of stream evaluation",
                       PlanRefinement(symbolic, [], refined, preimage, cost=cost))

    def _round(self, run: RefinementRun, instances: list[tuple[StreamDecl, dict[str, str]]],
               facts: set[Atom], drawn: dict[tuple[str, tuple[str, ...]], int],
               done: set[tuple[str, tuple[str, ...]]]) -> list[Atom]:
        """Call every instance known at the round's start once; the new facts."""
        loaded = run.loaded
        new: list[Atom] = []
        for stream, binding in instances:  # grown after the round, not during it
            key = _key(stream, binding)
            if key in done:
                continue
            if run.out_of_time():
                break
            inputs = key[1]
            if is_rule(stream.name):
                outputs: tuple | None = ()
                done.add(key)
            else:
                with run.clock.phase("sampling"):
                    outputs = run.samplers.first(stream.name, inputs, None, drawn.get(key, 0))
                if outputs is None:
                    if key in run.samplers.enumerated or not stream.outputs:
                        done.add(key)
                    continue
                drawn[key] = drawn.get(key, 0) + 1
                if not stream.outputs:
                    done.add(key)  # a test that held: its facts are known for good
            assert outputs is not None
            full = dict(binding)
            full.update(zip(stream.outputs, (loaded.session.intern(v) for v in outputs)))
            for atom in stream.certified:
                fact = Atom(atom.predicate, tuple(full.get(a, a) for a in atom.args))
                if fact not in facts:
                    new.append(fact)
                    facts.add(fact)
        return new

    def stats(self) -> LoopStats:
        return LoopStats(constraints_at_end=0, max_level=self.rounds)

    def feedback_stats(self) -> None:
        return None


class _Instances:
    """Every stream instance (stream, input binding) whose domain holds over the known facts,
    in the order they were found. Each round joins the domains only through the facts the
    last round added (semi-naive): joining every domain over every fact again each round
    cost PDDLStream's rmmp example 16 of its 35 s, twice a round (the rounds and the check
    that all is done), as the sampled configurations grew."""

    def __init__(self, streams: tuple[StreamDecl, ...]) -> None:
        self.streams = streams
        self.known: list[tuple[StreamDecl, dict[str, str]]] = []
        self._keys: set[tuple[str, tuple[str, ...]]] = set()

    def grow(self, index: dict[str, list[tuple[str, ...]]], new: list[Atom] | None,
             out_of_time: Callable[[], bool] = lambda: False) -> bool:
        """Add the instances ``new`` facts (already in ``index``) make; None: all of them.
        False when ``out_of_time`` cut it short (the run must end then: what was not joined
        is not joined again). rmmp's 26th round joined 7k new facts for 12 s past its limit."""
        added: dict[str, list[tuple[str, ...]]] = defaultdict(list)
        for fact in new or ():
            added[fact.predicate].append(fact.args)
        for stream in self.streams:
            bindings = (join_domain(stream.domain, index) if new is None
                        else _through_new(stream.domain, index, added))
            for count, binding in enumerate(bindings):
                if count % 1000 == 999 and out_of_time():
                    return False
                if all(v in binding for v in stream.inputs):
                    inputs = {v: binding[v] for v in stream.inputs}
                    key = _key(stream, inputs)
                    if key not in self._keys:
                        self._keys.add(key)
                        self.known.append((stream, inputs))
        return True


def _through_new(atoms: tuple[Atom, ...], index: dict[str, list[tuple[str, ...]]],
                 added: dict[str, list[tuple[str, ...]]]) -> Iterator[dict[str, str]]:
    """The bindings of ``atoms`` over ``index`` in which at least one atom is a new fact
    (``added``): each atom in turn is bound to a new fact, the rest joined over all."""
    for i, atom in enumerate(atoms):
        rest = [a for j, a in enumerate(atoms) if j != i]
        for args in added.get(atom.predicate, ()):
            if len(args) != len(atom.args):
                continue
            start = bind_terms(atom.args, args, {})
            if start is not None:
                yield from join_domain_from(rest, index, start)


def _key(stream: StreamDecl, binding: dict[str, str]) -> tuple[str, tuple[str, ...]]:
    return (stream.name, tuple(binding[v] for v in stream.inputs))
