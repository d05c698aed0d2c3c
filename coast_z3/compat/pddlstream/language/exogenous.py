"""``pddlstream.language.exogenous``: PDDLStream's switches for exogenous (init-only) facts.

coast-z3 compiles them the same way whatever the switches say; scripts may still set them."""

EXOGENOUS_AXIOMS = True
REPLACE_STREAM = True
