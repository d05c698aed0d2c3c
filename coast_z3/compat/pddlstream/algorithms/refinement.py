"""``pddlstream.algorithms.refinement``: PDDLStream's refinement switch (no effect here)."""

CONSTRAIN_PLANS = False
