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


def goal_layer(task: GroundTask) -> int | None:
    """The first layer of the relaxed planning graph holding every positive goal fact (0
    when the initial state has them), or None when the relaxation never reaches them.

    Layer 0 is the initial state closed under the axioms; layer k + 1 adds the effects of
    every action (and every conditional effect) whose positive conditions hold in layer k,
    closed again under the axioms' positive bodies."""
    reached: set[int] = set(task.initial_state())
    goal = task.goal_pos
    pending_goal = [g for g in goal if g not in reached]
    if not pending_goal:
        return 0
    # counters of unmet positive conditions, per relaxed operator (an action, or one of
    # its conditional effects with the action's precondition) and per axiom
    pre: list[tuple[int, ...]] = []
    add: list[tuple[int, ...]] = []
    for action in task.actions:
        pre.append(action.pre_pos)
        add.append(action.add)
        for effect in action.conditional:
            pre.append(tuple(set(action.pre_pos) | set(effect.cond_pos)))
            add.append(effect.add)
    ops = len(pre)
    for axiom in task.axioms:
        pre.append(axiom.body_pos)
        add.append((axiom.head,))
    waiting: dict[int, list[int]] = {}
    unmet = [0] * len(pre)
    for op, conditions in enumerate(pre):
        missing = [f for f in set(conditions) if f not in reached]
        unmet[op] = len(missing)
        for f in missing:
            waiting.setdefault(f, []).append(op)
    ready_actions = [op for op in range(ops) if not unmet[op]]
    ready_axioms = [op for op in range(ops, len(pre)) if not unmet[op]]
    fired = [False] * len(pre)

    def reach(facts, frontier_actions: list[int], frontier_axioms: list[int]) -> None:
        for f in facts:
            if f in reached:
                continue
            reached.add(f)
            for op in waiting.pop(f, ()):
                unmet[op] -= 1
                if not unmet[op]:
                    (frontier_axioms if op >= ops else frontier_actions).append(op)

    def close(axioms: list[int], frontier_actions: list[int]) -> None:
        # the axioms' consequences belong to the layer that enabled them
        while axioms:
            op = axioms.pop()
            if not fired[op]:
                fired[op] = True
                reach(add[op], frontier_actions, axioms)

    close(ready_axioms, ready_actions)
    layer = 0
    while ready_actions:
        layer += 1
        current, ready_actions = ready_actions, []
        axioms: list[int] = []
        for op in current:
            if not fired[op]:
                fired[op] = True
                reach(add[op], ready_actions, axioms)
        close(axioms, ready_actions)
        if all(g in reached for g in pending_goal):
            return layer
    return None
