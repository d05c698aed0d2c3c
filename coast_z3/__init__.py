"""coast-z3: task and motion planning with a Z3 SMT task planner and learned constraints.

The top-level package stays light on purpose: a one-shot ``coast-z3 plan`` must not pay for
PyBullet, the VLM SDKs or NumPy at import time, so subpackages are imported where used.
"""

__version__ = "0.1.0"
