"""The module paths PDDLStream users import, backed by coast-z3.

Either change ``pddlstream`` to ``coast_z3.compat.pddlstream`` in the imports, or keep them and
call :func:`alias` once before importing (it registers these modules under the ``pddlstream``
names in ``sys.modules``; an installed PDDLStream is left alone unless ``force=True``)::

    import coast_z3.compat.pddlstream as compat
    compat.alias()
    from pddlstream.algorithms.meta import solve
    from pddlstream.language.generator import from_gen_fn, from_fn, from_test
"""

from __future__ import annotations

import importlib
import sys

MODULES = ("algorithms", "algorithms.meta", "algorithms.focused", "algorithms.incremental",
           "algorithms.common", "algorithms.constraints", "algorithms.downward",
           "algorithms.search",
           "algorithms.instantiate_task", "algorithms.instantiation", "algorithms.refinement",
           "algorithms.visualization",
           "language", "language.constants", "language.generator", "language.stream",
           "language.function", "language.external", "language.exogenous", "language.object",
           "language.temporal", "language.optimizer", "language.statistics", "utils")


def alias(force: bool = False) -> None:
    """Make ``import pddlstream...`` resolve to these modules (opt-in, process-wide)."""
    if "pddlstream" in sys.modules and not force:
        existing = sys.modules["pddlstream"]
        if getattr(existing, "__name__", "") != __name__:
            raise RuntimeError("a real pddlstream package is already imported; pass "
                               "force=True to replace it in sys.modules")
    sys.modules["pddlstream"] = sys.modules[__name__]
    for name in MODULES:
        sys.modules[f"pddlstream.{name}"] = importlib.import_module(f"{__name__}.{name}")
