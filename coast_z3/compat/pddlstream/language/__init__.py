"""``pddlstream.language``."""
