"""``pddlstream.language.generator``: the generator wrappers.

Everything is coast-z3's (``coast_z3.streams.generator``) except where PDDLStream's module
means something else by the same name: here ``universe_test`` and ``empty_test`` are plain
predicates (always true / always false), meant to be wrapped with ``from_test``, and
``Output`` is a plain tuple, as in PDDLStream.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from coast_z3.streams.generator import (  # noqa: F401
    INF,
    BoundedGenerator,
    WildOutput,
    fn_from_constant,
    from_constant,
    from_fn,
    from_gen_fn,
    from_list_fn,
    from_list_gen_fn,
    from_sampler,
    from_test,
    get_next,
    negate_test,
)

from .constants import Output  # noqa: F401

universe_test = fn_from_constant(True)
empty_test = fn_from_constant(False)


def outputs_from_boolean(boolean: Any) -> tuple | None:
    """A test's answer as a stream output: ``()`` when true, ``None`` (nothing) when false."""
    return () if boolean else None


def from_gen(generator: Iterable) -> Callable[..., Iterator[list]]:
    """A stream function that ignores its inputs and draws from one shared iterable."""
    shared = iter(generator)
    return from_gen_fn(lambda *args, **kwargs: shared)


def empty_gen() -> Callable[..., Iterator[list]]:
    return from_gen([])


def accelerate_list_gen_fn(list_gen_fn: Callable[..., Iterator[list]], num_elements: int = 1,
                           max_attempts: int = 1, max_time: float = INF
                           ) -> Callable[..., Iterator[list]]:
    """Each call draws up to ``max_attempts`` times, until ``num_elements`` outputs or
    ``max_time`` seconds, and yields what it got as one list."""
    def accelerated(*inputs):
        generator = list_gen_fn(*inputs)
        done = False
        while not done:
            began, elements = time.time(), []
            for _ in range(max_attempts):
                if done or len(elements) >= num_elements or time.time() - began >= max_time:
                    break
                batch, done = get_next(generator)
                elements.extend(batch)
            yield elements

    return accelerated
