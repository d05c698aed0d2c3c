"""``pddlstream.algorithms.instantiation``: PDDLStream's instantiation switch (no effect here)."""

USE_RELATION = False
