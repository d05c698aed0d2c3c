"""``pddlstream.algorithms.meta``: ``solve`` with PDDLStream's keywords, and ``create_parser``.

PDDLStream's algorithm names are mapped to coast-z3 methods by ``coast_z3.refine.solve``
(``ALGORITHM_METHODS``; docs/pddlstream.md), so ``solve(problem, algorithm=args.algorithm)``
runs unchanged.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from coast_z3.refine import solve as _core
from coast_z3.refine.solve import ALGORITHM_METHODS  # noqa: F401

from .common import record

FOCUSED_ALGORITHMS = ["focused", "binding", "adaptive"]
ALGORITHMS = ["incremental"] + FOCUSED_ALGORITHMS
DEFAULT_ALGORITHM = "adaptive"


def solve(problem, **kwargs: Any):
    """coast-z3's ``solve`` (``coast_z3.refine.solve``), also filling ``common.SOLUTIONS``;
    with PDDLStream's shared optimistic outputs unless ``shared_outputs=False``."""
    kwargs.setdefault("shared_outputs", True)
    start = time.perf_counter()
    solution = _core.solve(problem, **kwargs)
    record(solution.plan, solution.cost, time.perf_counter() - start)
    return solution


def create_parser(default_algorithm: str = DEFAULT_ALGORITHM) -> argparse.ArgumentParser:
    """The command line PDDLStream examples start from: ``-a/--algorithm`` and ``-u/--unit``."""
    parser = argparse.ArgumentParser()
    parser.add_argument("-a", "--algorithm", type=str, default=default_algorithm,
                        choices=ALGORITHMS, required=False,
                        help="the PDDLStream algorithm (mapped to a coast-z3 method)")
    parser.add_argument("-u", "--unit", action="store_true", help="uses unit costs")
    return parser


def solve_restart(problem, max_time: float = float("inf"), max_restarts: int = 0,
                  iteration_time: float = float("inf"), abort: bool = True, **kwargs):
    """``solve`` once (coast-z3's loop restarts internally; ``max_restarts`` is accepted)."""
    return solve(problem, max_time=max_time, **kwargs)


def analyze_goal(problem, **kwargs):
    """PDDLStream's goal analysis is a debugging aid; nothing to report here (None)."""
    return None


__all__ = ["ALGORITHMS", "DEFAULT_ALGORITHM", "FOCUSED_ALGORITHMS", "analyze_goal",
           "create_parser", "solve", "solve_restart"]
