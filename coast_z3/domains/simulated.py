"""One problem of a simulated domain: its world, its scene and its PDDLStream problem.

A simulated domain's streams run in the problem's own PyBullet world, so the world must live
as long as the problem is used; the record keeps the three together. The scene is the
domain's own (Shelf's tiles, Packing's items and box, Cooking's surfaces).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, TypeVar

from ..sim.world import World
from ..streams.language import PDDLProblem

SceneT = TypeVar("SceneT")


@dataclass(frozen=True, slots=True)
class SimulatedProblem(Generic[SceneT]):
    """The world the streams run in, the domain's scene in it and the PDDLStream problem.
    A domain names its kind for annotations (``ShelfProblem = SimulatedProblem[ShelfScene]``)
    and builds it unparameterised: calling the alias fails on a frozen slotted class (it
    sets ``__orig_class__``)."""

    world: World
    scene: SceneT
    pddl: PDDLProblem
