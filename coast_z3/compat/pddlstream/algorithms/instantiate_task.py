"""``pddlstream.algorithms.instantiate_task``: PDDLStream's grounding switch.

coast-z3 grounds with its own grounder whatever ``FD_INSTANTIATE`` says (docs/pddlstream.md)."""

FD_INSTANTIATE = True
