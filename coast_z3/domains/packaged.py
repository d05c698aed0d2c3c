"""The files a bundled TAMP domain ships as package data, read one way for every domain.

Each simulated domain package (Shelf, Packing, Cooking) holds ``domain.pddl``,
``stream.pddl``, ``grasp.txt`` (what the VLM reads about grasps and approaches) and its
hand-written ``reference_constraints.py``. They are read through :mod:`importlib.resources`,
so an installed wheel (a zip import included) finds them as the source tree does.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from dataclasses import dataclass
from importlib import resources
from pathlib import Path


@dataclass(frozen=True, slots=True)
class DomainFiles:
    """The texts of one domain package's data files."""

    package: str
    domain_pddl: str
    stream_pddl: str
    grasp_specification: str
    #: the hand-written reference constraints file (not VLM output: a person wrote it)
    reference_constraints: str

    def reference_constraints_path(self) -> AbstractContextManager[Path]:
        """The reference file as a path the constraint loader can open (a context manager:
        from a zip import it is a temporary copy)."""
        return resources.as_file(resources.files(self.package)
                                 .joinpath("reference_constraints.py"))


def domain_files(package: str) -> DomainFiles:
    """Read ``package``'s data files (see the module docstring)."""
    def text(name: str) -> str:
        return resources.files(package).joinpath(name).read_text(encoding="utf-8")

    return DomainFiles(package, text("domain.pddl"), text("stream.pddl"), text("grasp.txt"),
                       text("reference_constraints.py"))
