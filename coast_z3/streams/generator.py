"""PDDLStream's generator wrappers, with the same behaviour (our own implementation).

A *stream function* maps input values to an iterator; each ``next`` gives a **list** of output
tuples (possibly empty: "nothing this time, ask again"), and the iterator ends when the stream
is enumerated. The wrappers adapt the shapes users write:

============================  ==========================================================
``from_gen_fn(g)``            ``g`` yields one output tuple per call (``None``: none now)
``from_list_gen_fn(g)``       ``g`` yields lists of output tuples (already the shape)
``from_sampler(s, n)``        ``s(*inputs)`` returns one output tuple; asked up to ``n`` times
``from_list_fn(f)``           ``f`` returns one list of output tuples; enumerated after one call
``from_fn(f)``                ``f`` returns one output tuple, or ``None`` for none
``from_test(t)``              ``t`` returns a truth value: ``[()]`` when true, ``[]`` when false
``from_constant(c)``          always the output tuple ``c``, once
``fn_from_constant(c)``       a plain function returning ``c`` (for ``:function`` streams)
``negate_test(t)``            ``not t(...)``
``universe_test``             a test that is always true; ``empty_gen()`` yields nothing
============================  ==========================================================
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from itertools import count
from typing import Any, NamedTuple

INF = math.inf


class WildOutput(NamedTuple):
    """An output tuple with extra ("wild") facts the stream certifies besides ``:certified``."""

    values: tuple = ()
    facts: tuple = ()


Output = WildOutput  # the name PDDLStream code imports for the same pair


class BoundedGenerator(Iterator):
    """An iterator that knows it is enumerated after ``max_calls`` calls, so the last call
    already says "no more" instead of needing one more empty call."""

    def __init__(self, generator: Iterator, max_calls: float = INF) -> None:
        self.generator = generator
        self.max_calls = max_calls
        self.calls = 0

    @property
    def enumerated(self) -> bool:
        return self.calls >= self.max_calls

    def __next__(self):
        if self.enumerated:
            raise StopIteration
        self.calls += 1
        return next(self.generator)


def get_next(generator: Iterator, default: Any = None) -> tuple[Any, bool]:
    """(next list of outputs or ``default``, whether the generator is now enumerated)."""
    enumerated = False
    try:
        values = next(generator)
    except StopIteration:
        values, enumerated = ([] if default is None else default), True
    if isinstance(generator, BoundedGenerator):
        enumerated = enumerated or generator.enumerated
    return values, enumerated


ListGenFn = Callable[..., Iterator[list]]


def from_list_gen_fn(list_gen_fn: ListGenFn) -> ListGenFn:
    return list_gen_fn


def from_gen_fn(gen_fn: Callable[..., Iterator]) -> ListGenFn:
    def list_gen_fn(*args, **kwargs):
        for outputs in gen_fn(*args, **kwargs):
            yield [] if outputs is None else [outputs]

    return list_gen_fn


def from_sampler(sampler: Callable, max_attempts: float = INF) -> ListGenFn:
    def gen_fn(*inputs):
        attempts = count()
        while next(attempts) < max_attempts:
            yield sampler(*inputs)

    return from_gen_fn(gen_fn)


def from_list_fn(list_fn: Callable[..., list]) -> ListGenFn:
    return lambda *args, **kwargs: BoundedGenerator(iter([list_fn(*args, **kwargs)]),
                                                    max_calls=1)


def from_fn(fn: Callable) -> ListGenFn:
    def list_fn(*args, **kwargs):
        outputs = fn(*args, **kwargs)
        return [] if outputs is None else [outputs]

    return from_list_fn(list_fn)


def from_test(test: Callable[..., bool]) -> ListGenFn:
    return from_fn(lambda *args, **kwargs: () if test(*args, **kwargs) else None)


def fn_from_constant(constant: Any) -> Callable:
    return lambda *args, **kwargs: constant


def from_constant(constant: Any) -> ListGenFn:
    return from_fn(fn_from_constant(constant))


def negate_test(test: Callable[..., bool]) -> Callable[..., bool]:
    return lambda *args, **kwargs: not test(*args, **kwargs)


def empty_gen() -> ListGenFn:
    return lambda *args, **kwargs: iter([])


universe_test = from_test(lambda *args, **kwargs: True)
