"""``pddlstream.algorithms``."""
