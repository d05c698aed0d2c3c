"""The bundled TAMP domains, by name: what ``solve``, ``infer``, ``render`` and
``constraints check`` need to know about a domain, behind one small record.

A domain contributes its benchmark problems (indices sorted by size), the picture and text
description of a problem's scene, the grasp specification and its reference constraints file.
The paper's Shelf, Packing and Cooking register here the same way as the toy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..errors import CoastZ3Error
from ..streams.language import PDDLProblem


@dataclass(frozen=True, slots=True)
class BundledDomain:
    name: str
    summary: str
    size: int  # problems in the benchmark set
    problem: Callable[[int], PDDLProblem]
    render_png: Callable[[int], bytes]
    describe: Callable[[int], str]
    grasp_specification: str
    reference_constraints: str

    def check_index(self, index: int) -> int:
        if not 0 <= index < self.size:
            raise CoastZ3Error(f"the {self.name} benchmark set has problems 0 to "
                               f"{self.size - 1}, not {index}")
        return index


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
        picture.GRASP_SPECIFICATION, toy.REFERENCE_CONSTRAINTS)


_FACTORIES: dict[str, Callable[[], BundledDomain]] = {"toy": _toy}


def domain_names() -> tuple[str, ...]:
    return tuple(_FACTORIES)


def get_domain(name: str) -> BundledDomain:
    """The bundled domain ``name``; a clear error lists the others."""
    factory = _FACTORIES.get(name)
    if factory is None:
        raise CoastZ3Error(f"unknown domain {name!r}; bundled domains: "
                           f"{', '.join(_FACTORIES)}")
    return factory()
