"""``pddlstream.utils``: the small helpers PDDLStream examples import, with the same behaviour.

``Profiler`` is a working no-op context manager here (PDDLStream prints a cProfile table);
see docs/pddlstream.md for every name that does nothing.
"""

from __future__ import annotations

import os
import random
import shutil
import time
from collections import defaultdict
from collections.abc import Callable, Hashable, Iterable, Iterator, Sequence
from itertools import count
from typing import Any

from coast_z3.streams.generator import negate_test
from coast_z3.streams.language import INF, read

__all__ = [
    "INF", "SEPARATOR", "Profiler", "Verbose", "elapsed_time", "ensure_dir", "find",
    "find_unique", "flatten", "get_file_path", "get_mapping", "implies", "inclusive_range",
    "inf_generator", "irange", "is_hashable", "neighbors_from_orders", "negate_test",
    "randomize", "read", "read_pddl", "safe_apply_mapping", "safe_rm_dir", "safe_zip",
    "sorted_str_from_list", "str_eq", "str_from_object", "user_input", "value_or_id", "write",
]

SEPARATOR = "\n" + 80 * "-" + "\n"
user_input = input
inf_generator = count


def elapsed_time(start_time: float) -> float:
    return time.time() - start_time


def write(filename: str, string: str) -> None:
    with open(filename, "w", encoding="utf-8") as handle:
        handle.write(string)


def read_pddl(this_file: str, pddl_filename: str) -> str:
    """The text of ``pddl_filename`` next to ``this_file`` (a script's ``__file__``)."""
    return read(os.path.join(os.path.dirname(os.path.abspath(this_file)), pddl_filename))


def get_file_path(file: str, rel_path: str) -> str:
    return os.path.join(os.path.dirname(os.path.abspath(file)), rel_path)


def ensure_dir(path: str) -> None:
    """Create the directory part of ``path`` (PDDLStream's meaning: the dirname)."""
    directory = os.path.dirname(path)
    if directory and not os.path.exists(directory):
        os.makedirs(directory)


def safe_rm_dir(directory: str) -> None:
    if os.path.exists(directory):
        shutil.rmtree(directory)


def safe_zip(first: Sequence, second: Sequence):
    if len(first) != len(second):
        raise ValueError(f"safe_zip: lengths differ ({len(first)} != {len(second)})")
    return zip(first, second)


def get_mapping(first: Sequence, second: Sequence) -> dict:
    return dict(safe_zip(first, second))


def safe_apply_mapping(sequence: Iterable, mapping: dict) -> tuple:
    return tuple(mapping[e] for e in sequence)


def flatten(iterable_of_iterables: Iterable[Iterable]) -> Iterator:
    return (item for items in iterable_of_iterables for item in items)


def find(test: Callable[[Any], bool], sequence: Iterable) -> Any:
    return next((item for item in sequence if test(item)), None)


def find_unique(test: Callable[[Any], bool], sequence: Iterable) -> Any:
    found = [item for item in sequence if test(item)]
    if len(found) != 1:
        raise RuntimeError(f"expected exactly one element satisfying the test, found "
                           f"{len(found)}")
    return found[0]


def implies(a: Any, b: Any) -> bool:
    return bool(not a or b)


def irange(start: float, end: float | None = None, step: float = 1) -> Iterator:
    """``range`` that also takes ``end=INF`` (an endless count)."""
    if end is None:
        start, end = 0, start
    n = start
    while n < end:
        yield n
        n += step


def inclusive_range(start: float, stop: float, step: float = 1) -> list:
    """``arange(start, stop, step)`` with ``stop`` appended when the last step lands on it."""
    import numpy as np

    sequence = list(np.arange(start, stop, step))
    if sequence and sequence[-1] == stop:
        sequence.append(stop)
    return sequence


def randomize(iterable: Iterable, rng: random.Random | None = None) -> list:
    """A shuffled list. PDDLStream shuffles with the global ``random``; pass ``rng`` to
    avoid global state (examples that call it without one get PDDLStream's behaviour)."""
    sequence = list(iterable)
    (rng or random).shuffle(sequence)
    return sequence


def is_hashable(value: Any) -> bool:
    return isinstance(value, Hashable) and _hashes(value)


def _hashes(value: Any) -> bool:
    try:
        hash(value)
    except TypeError:
        return False
    return True


def value_or_id(value: Any) -> Any:
    return value if is_hashable(value) else id(value)


def str_eq(s1: str, s2: str, ignore_case: bool = True) -> bool:
    return s1.lower() == s2.lower() if ignore_case else s1 == s2


def str_from_object(obj: Any, ndigits: int | None = None) -> str:
    """PDDLStream's readable form: lists in brackets, tuples in parentheses, dicts and sets
    sorted; floats rounded to ``ndigits`` when given."""
    if type(obj) is list:
        return "[" + ", ".join(str_from_object(x, ndigits) for x in obj) + "]"
    if type(obj) is tuple:
        return "(" + ", ".join(str_from_object(x, ndigits) for x in obj) + ")"
    if isinstance(obj, dict):
        items = sorted(obj.items(), key=lambda kv: str_from_object(kv[0], ndigits))
        return "{" + ", ".join(f"{str_from_object(k, ndigits)}: {str_from_object(v, ndigits)}"
                               for k, v in items) + "}"
    if type(obj) in (set, frozenset):
        return "{" + ", ".join(sorted(str_from_object(x, ndigits) for x in obj)) + "}"
    if ndigits is not None and isinstance(obj, float):
        obj = round(obj, ndigits)
    return repr(obj)


def sorted_str_from_list(obj: Iterable, **kwargs: Any) -> str:
    return "[" + ", ".join(sorted(str_from_object(x, **kwargs) for x in obj)) + "]"


def neighbors_from_orders(orders: Iterable[tuple]) -> tuple[dict, dict]:
    """(incoming, outgoing) adjacency of a set of ``(before, after)`` edges."""
    incoming, outgoing = defaultdict(set), defaultdict(set)
    for before, after in orders:
        incoming[after].add(before)
        outgoing[before].add(after)
    return incoming, outgoing


class Profiler:
    """A no-op stand-in for PDDLStream's cProfile wrapper: the ``with`` block just runs."""

    def __init__(self, field: str = "tottime", num: int = 10) -> None:
        self.field, self.num = field, num

    def __enter__(self) -> Profiler:
        return self

    def __exit__(self, *exc: Any) -> None:
        return None


class Verbose:
    """PDDLStream silences stdout inside ``with Verbose(False)``; here it only runs the block
    (the library logs instead of printing)."""

    def __init__(self, verbose: bool = False) -> None:
        self.verbose = verbose

    def __enter__(self) -> Verbose:
        return self

    def __exit__(self, *exc: Any) -> None:
        return None
