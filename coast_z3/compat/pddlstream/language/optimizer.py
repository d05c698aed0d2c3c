"""``pddlstream.language.optimizer``: the output shape of PDDLStream optimizer streams.

Optimizers (``:optimizer`` blocks in stream.pddl) are not supported; the name exists so that
scripts that import it load (docs/pddlstream.md)."""

from __future__ import annotations


class OptimizerOutput:
    def __init__(self, assignments=(), facts=(), infeasible=()) -> None:
        self.assignments = list(assignments)
        self.facts = list(facts)
        self.infeasible = [frozenset(x) for x in infeasible]

    def __bool__(self) -> bool:
        return bool(self.assignments)

    def __repr__(self) -> str:
        return f"OptimizerOutput(assignments={self.assignments!r}, facts={self.facts!r})"



__all__ = ["OptimizerOutput"]
