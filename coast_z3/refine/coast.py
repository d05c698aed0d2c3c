"""COAST's prefix-specific blocks, as a rewrite of the PDDL model (as COAST does for FD).

Every action ``a`` gets a *log* effect ``(log-a args)`` and a precondition ``(not (fail-a
args))``. A refinement failure at step ``k`` of plan ``a_0 .. a_n`` blocks exactly the failed
continuation of the failed prefix: the action schema of ``a_{k-1}`` gets the conditional effect
``(when (and (= params args_{k-1}) (log-a_0 args_0) ... (log-a_{k-2} args_{k-2}))
(fail-a_k args_k))``, so ``a_k`` becomes impossible after that prefix; a failure at step 0 puts
``(fail-a_0 args_0)`` into the initial state. The rewrite is built on our parsed model (COAST
edits PDDL text), and the same domain serves Fast Downward (``coast+fd``) and the SAT planners
(``coast+z3``: COAST's overhead on the Z3 planner, re-grounding after every failure).

Status: the rewrite is complete and tested; the method is not offered by ``solve`` yet. Its
blocks name the symbolic samples (optimistic objects) of the failed plan, so after each failure
the loop gives the instances involved a fresh optimistic copy (``copies`` in
``streams.optimistic.instantiate``) and grounds the rewritten task again. On the toy world this
loops: the shortest plan keeps placing the red block at a *fresh* goal pose instead of moving
the blocker (45 failures in 60 s). COAST bounds this with its complexity limit and its queue
of (plan, constraints) pairs revisited by priority; both are still to do.
"""

from __future__ import annotations

from dataclasses import replace

from ..constraints.to_pddl import move_to_constants
from ..pddl.model import (
    Add,
    And,
    AndEffect,
    Atom,
    Domain,
    Equal,
    Not,
    Predicate,
    Problem,
    When,
)

LOG, FAIL = "coast-log-", "coast-fail-"


class CoastMethod:
    name = "coast"

    def __init__(self) -> None:
        self.blocks: list[tuple[tuple[tuple[str, tuple[str, ...]], ...], int]] = []

    def learn(self, failure, block, constraints):
        del block  # COAST blocks the plan prefix, not the state-action pair
        self.blocks.append((tuple(failure.plan), failure.step))
        return constraints

    def rewrite(self, domain: Domain, problem: Problem) -> tuple[Domain, Problem]:
        return coast_rewrite(domain, problem, self.blocks)


def coast_rewrite(domain: Domain, problem: Problem,
                  blocks: list[tuple[tuple[tuple[str, tuple[str, ...]], ...], int]]
                  ) -> tuple[Domain, Problem]:
    predicates = list(domain.predicates)
    extra_effects: dict[str, list] = {a.name: [] for a in domain.actions}
    init = list(problem.init)
    named: set[str] = set()
    for action in domain.actions:
        predicates.append(Predicate(LOG + action.name, action.parameters))
        predicates.append(Predicate(FAIL + action.name, action.parameters))
    for plan, k in blocks:
        name, args = plan[k]
        failed = Atom(FAIL + name, tuple(args))
        if k == 0:
            init.append(failed)
            continue
        previous_name, previous_args = plan[k - 1]
        previous = domain.action(previous_name)
        condition = [Equal(p.name, a) for p, a in zip(previous.parameters, previous_args)]
        condition += [Atom(LOG + n, tuple(a)) for n, a in plan[:k - 1]]
        extra_effects[previous_name].append(When(And(tuple(condition)), Add(failed)))
        named.update(args)
        named.update(previous_args)
        for _, a in plan[:k - 1]:
            named.update(a)
    actions = []
    for action in domain.actions:
        params = tuple(p.name for p in action.parameters)
        actions.append(replace(
            action,
            precondition=And((action.precondition, Not(Atom(FAIL + action.name, params)))),
            effect=AndEffect((action.effect, Add(Atom(LOG + action.name, params)),
                              *extra_effects[action.name]))))
    requirements = tuple(dict.fromkeys(domain.requirements + (
        ":negative-preconditions", ":conditional-effects", ":equality")))
    new_domain = replace(domain, requirements=requirements, predicates=tuple(predicates),
                         actions=tuple(actions))
    new_problem = replace(problem, init=tuple(init))
    return move_to_constants(new_domain, new_problem, named)
