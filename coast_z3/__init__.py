"""coast-z3: task and motion planning with a Z3 SMT task planner and learned constraints.

The top-level package stays light on purpose: a one-shot ``coast-z3 plan`` must not pay for
PyBullet, the VLM SDKs or NumPy at import time, so subpackages are imported where used.
"""

__version__ = "0.1.0"

# The PDDLStream-style public surface, imported on first use (PEP 562) so that
# ``import coast_z3`` (and the command line) stays cheap.
_LAZY = {
    "solve": "coast_z3.refine.solve",
    "PDDLProblem": "coast_z3.streams.language",
    "Action": "coast_z3.streams.language",
    "Solution": "coast_z3.streams.language",
    "And": "coast_z3.streams.language",
    "Or": "coast_z3.streams.language",
    "Not": "coast_z3.streams.language",
    "Equal": "coast_z3.streams.language",
    "Exists": "coast_z3.streams.language",
    "ForAll": "coast_z3.streams.language",
    "Imply": "coast_z3.streams.language",
    "print_solution": "coast_z3.streams.language",
    "INF": "coast_z3.streams.language",
    "read": "coast_z3.streams.language",
    "from_gen_fn": "coast_z3.streams.generator",
    "from_fn": "coast_z3.streams.generator",
    "from_test": "coast_z3.streams.generator",
    "from_list_fn": "coast_z3.streams.generator",
    "from_list_gen_fn": "coast_z3.streams.generator",
    "from_sampler": "coast_z3.streams.generator",
    "from_constant": "coast_z3.streams.generator",
    "fn_from_constant": "coast_z3.streams.generator",
    "negate_test": "coast_z3.streams.generator",
    "universe_test": "coast_z3.streams.generator",
    "empty_gen": "coast_z3.streams.generator",
    "StreamInfo": "coast_z3.streams.info",
    "FunctionInfo": "coast_z3.streams.info",
    "PartialInputs": "coast_z3.streams.info",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'coast_z3' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted([*globals(), *_LAZY])
