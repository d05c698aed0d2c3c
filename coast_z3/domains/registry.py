"""The TAMP domains, by name: what ``solve``, ``infer``, ``render`` and ``constraints
check`` need to know about a domain, behind one small record.

A domain contributes its benchmark problems (indices sorted by size), the picture and text
description of a problem's scene, the grasp specification, its hand-written reference
constraints file and, for a simulated domain, a physics replay of a plan. The bundled domains
(toy, Shelf, Packing, Cooking) and a user's own register the same way:
``register_domain(name, factory)``, where ``factory()`` builds the :class:`BundledDomain`
when the domain is first asked for (so listing domains imports no simulator).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

from ..errors import CoastZ3Error
from ..streams.language import PDDLProblem
from .context import ProblemContext


class ExecutionResult(Protocol):
    """What a physics replay reports: did the plan do what it says, and why not."""

    ok: bool
    reason: str


#: ``execute(index, plan, gif_path_or_None)``: replay ``plan`` (actions with real values)
Execute = Callable[[int, Sequence, "str | None"], ExecutionResult]


@dataclass(frozen=True, slots=True)
class BundledDomain:
    name: str
    summary: str
    size: int  # problems in the benchmark set
    problem: Callable[[int], PDDLProblem]
    render_png: Callable[[int], bytes]
    describe: Callable[[int], str]
    grasp_specification: str
    #: a constraints file written by a person (never shown to the VLM as an example)
    reference_constraints: str
    execute: Execute | None = None  # None: no physics to replay a plan in (the toy)
    problem_sizes: Callable[[int], int] | None = None  # index -> objects that vary (blocks)

    def check_index(self, index: int) -> int:
        if not 0 <= index < self.size:
            raise CoastZ3Error(f"the {self.name} benchmark set has problems 0 to "
                               f"{self.size - 1}, not {index}")
        return index

    def context(self, index: int) -> ProblemContext:
        """Problem ``index`` with its picture, description and grasp specification: what the
        VLM layer is given (:mod:`coast_z3.domains.context`)."""
        self.check_index(index)
        render_png, describe = self.render_png, self.describe
        return ProblemContext(self.problem(index), lambda: render_png(index),
                              lambda: describe(index), self.grasp_specification, self.name,
                              index)


def _toy() -> BundledDomain:
    from . import toy
    from .toy import picture

    def geometry(index: int):
        blocks, seed = toy.BENCHMARK[index]
        return toy.scene(blocks, seed)

    return BundledDomain(
        "toy", "blocks on a line; the goal region is occupied (numpy, no PyBullet)",
        len(toy.BENCHMARK), toy.benchmark_problem,
        lambda i: picture.render_png(geometry(i)), lambda i: picture.describe(geometry(i)),
        picture.GRASP_SPECIFICATION, toy.REFERENCE_CONSTRAINTS,
        problem_sizes=lambda i: toy.BENCHMARK[i][0])


def _simulated(package: str, summary: str, size: Callable[[tuple], int]) -> BundledDomain:
    """A PyBullet domain package (``shelf``, ``packing``, ``cooking``): its benchmark set, its
    ``picture`` and ``execute`` modules, each called with the problem's entry (``entry(i)``:
    the arguments that build problem ``i``); ``size(entry)`` is the part that varies."""
    import importlib

    module = importlib.import_module(f"{__package__}.{package}")
    picture = importlib.import_module(f"{__package__}.{package}.picture")
    execute = importlib.import_module(f"{__package__}.{package}.execute")
    entry = module.entry

    def execute_plan(index: int, plan: Sequence, gif: str | None = None) -> ExecutionResult:
        return execute.execute(*entry(index), plan, gif)

    return BundledDomain(
        package, summary, len(module.BENCHMARK), module.benchmark_problem,
        lambda i: picture.render_png(*entry(i)), lambda i: picture.describe(*entry(i)),
        module.GRASP_SPECIFICATION, module.REFERENCE_CONSTRAINTS, execute_plan,
        lambda i: size(entry(i)))


def _shelf() -> BundledDomain:
    return _simulated(
        "shelf", "the paper's Shelf: a 4x3 grid of tiles in a shelf open on one side, the red "
        "block to the middle tile (PyBullet, one Panda)", lambda entry: entry[0])


def _packing() -> BundledDomain:
    return _simulated(
        "packing", "the paper's Packing: slabs, big and small blocks into a box, then its "
        "lid (PyBullet, one Panda)", lambda entry: len(entry[0]))


def _cooking() -> BundledDomain:
    return _simulated(
        "cooking", "the paper's Cooking: two arms fry, steam and serve ingredients on plates, "
        "pots covered by lids (PyBullet, two Pandas)", lambda entry: entry[0])


_FACTORIES: dict[str, Callable[[], BundledDomain]] = {"toy": _toy, "shelf": _shelf,
                                                      "packing": _packing,
                                                      "cooking": _cooking}


def register_domain(name: str, factory: Callable[[], BundledDomain], *,
                    replace: bool = False) -> None:
    """Make ``factory()`` the domain ``name`` for ``solve``, ``render``, ``infer``,
    ``constraints check`` and ``list-domains``. The factory runs when the domain is first
    asked for; ``replace=True`` overrides a domain of that name (bundled ones included)."""
    if not name or any(c.isspace() for c in name):
        raise CoastZ3Error(f"a domain name is one word, got {name!r}")
    if name in _FACTORIES and not replace:
        raise CoastZ3Error(f"a domain named {name!r} is already registered "
                           "(replace=True overrides it)")
    _FACTORIES[name] = factory


def domain_names() -> tuple[str, ...]:
    return tuple(_FACTORIES)


def get_domain(name: str) -> BundledDomain:
    """The domain ``name``; a clear error lists the registered ones."""
    factory = _FACTORIES.get(name)
    if factory is None:
        raise CoastZ3Error(f"unknown domain {name!r}; registered domains: "
                           f"{', '.join(_FACTORIES)}")
    domain = factory()
    if not isinstance(domain, BundledDomain):
        raise CoastZ3Error(f"the factory of domain {name!r} returned "
                           f"{type(domain).__name__}, not a BundledDomain")
    if domain.name != name:
        domain = dataclasses.replace(domain, name=name)
    return domain
