"""A lower bound on the horizon: the goal's layer in the delete relaxation.

Both encodings (``seq`` and ∃-step) read every action's precondition in the state at the
start of its step and make its effects true in the next state, so a fact true after ``k``
steps is reached within ``k`` layers of the relaxed planning graph (deletes, negative
conditions and constraints ignored: each only removes plans). A horizon below the layer at
which every positive goal fact is first reached is therefore unsatisfiable, and the
planner does not ask the solver about it. Why: on the short tasks that make most of the
planner table, the calls at horizons 0 and 1 were two of three solver calls, and each Z3
call has a fixed cost of about a millisecond (docs/benchmarks.md, session 10).
"""

from __future__ import annotations

from ...pddl.task import GroundTask
from .guide import Relaxation


def goal_layer(task: GroundTask) -> int | None:
    """The first layer of the relaxed planning graph holding every positive goal fact (0
    when the initial state has them), or None when the relaxation never reaches them.

    Layer 0 is the initial state closed under the axioms; layer k + 1 adds the effects of
    every action (and every conditional effect) whose positive conditions hold in layer k,
    closed again under the axioms' positive bodies (in the layer that enabled them, where
    FF's exploration, :meth:`Relaxation.ff`, spends a layer on each)."""
    init = task.initial_state()
    pending_goal = [g for g in task.goal_pos if g not in init]
    if not pending_goal:
        return 0
    relaxed = Relaxation(task)
    add, pre_of, first_axiom = relaxed.add, relaxed.pre_of, relaxed.first_axiom
    unmet = [len(p) for p in relaxed.pre]  # unmet positive conditions, per operator
    fired = [False] * len(unmet)
    reached: set[int] = set()

    def reach(facts, actions: list[int], axioms: list[int]) -> None:
        for f in facts:
            if f in reached:
                continue
            reached.add(f)
            for op in pre_of[f]:
                unmet[op] -= 1
                if not unmet[op]:
                    (axioms if op >= first_axiom else actions).append(op)

    def close(axioms: list[int], actions: list[int]) -> None:
        while axioms:
            op = axioms.pop()
            if not fired[op]:
                fired[op] = True
                reach(add[op], actions, axioms)

    ready = [op for op in relaxed.free if op < first_axiom]
    axioms = [op for op in relaxed.free if op >= first_axiom]
    reach(init, ready, axioms)
    close(axioms, ready)
    layer = 0
    while ready:
        layer += 1
        current, ready = ready, []
        for op in current:
            if not fired[op]:
                fired[op] = True
                reach(add[op], ready, axioms)
        close(axioms, ready)
        if all(g in reached for g in pending_goal):
            return layer
    return None
