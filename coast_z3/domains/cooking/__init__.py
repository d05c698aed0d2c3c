"""Cooking, the paper's third domain: two arms fry, steam and serve ingredients.

Two Pandas, ``left`` (+y) and ``right`` (-y), face +x. Each has a plate (``plate-left``,
``plate-right``), a pot (``pot-left`` fries, ``pot-right`` steams) and a patch of table for a
lid (``table-left``, ``table-right``) beside it; ``plate-middle`` lies between them, the only
place both reach. Both pots start covered (``lid-left``, ``lid-right``). Ingredients, named by
their colour, start on the outer plates; the goal gives each a state (fried, steamed, raw)
and a plate. The symbolic domain (``domain.pddl``) knows none of the paper's five physical
facts; the streams (``streams.py``) meet them as IK, collision, placement and physics
failures, and ``reference_constraints.py``, hand-written, says them up front.

``problem(ingredients, seed)`` builds a problem; ``BENCHMARK`` is the fixed set of 30
(2, 3, 4, 5 ingredients with 8, 8, 7, 7 problems, sorted by size), every one solved with the
reference file in ``benchmarks/shelf.py --domain cooking``'s committed run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import OptionError
from ...sim.robot import PANDA_READY
from ...sim.world import World
from ...streams.language import PDDLProblem
from ..packaged import domain_files
from ..simulated import SimulatedProblem
from .scene import (
    ARMS,
    FRYER,
    INGREDIENT_COLOURS,
    LIDS,
    PLATES,
    POTS,
    STEAMER,
    TABLE_AREAS,
    CookingScene,
    build,
)
from .streams import CookingStreams

MIN_INGREDIENTS, MAX_INGREDIENTS = 2, 5
STATES = ("fried", "steamed", "raw")
START_PLATES = ("plate-left", "plate-right")
PLATE_CAPACITY = 3  # ingredients a plate holds at the start (at most: room to pick)
GOAL_CAPACITY = 2  # ingredients the goal asks of one plate: a third may pass through it
STEAMED_AT_MOST = 2  # the steamer holds two ingredients where the hand can reach them
#: each arm's home: the Panda's ready pose, hand pointing down 0.5 m above the table in front
#: of its base; grasps come from above, so pre-grasps are in the same family (short motions)
HOME = tuple(float(v) for v in PANDA_READY)


_FILES = domain_files(__package__)
DOMAIN_PDDL = _FILES.domain_pddl
STREAM_PDDL = _FILES.stream_pddl
GRASP_SPECIFICATION = _FILES.grasp_specification
#: the hand-written reference constraints file (not VLM output: a person wrote it)
REFERENCE_CONSTRAINTS = _FILES.reference_constraints
reference_constraints_path = _FILES.reference_constraints_path


@dataclass(frozen=True, slots=True)
class Task:
    """Where each ingredient starts and what the goal asks of it."""

    start: tuple[tuple[str, str], ...]  # (ingredient, plate)
    goal: tuple[tuple[str, str, str], ...]  # (ingredient, state, plate)


def task(ingredients: int, seed: int) -> Task:
    """The seeded task: ingredients on the two outer plates (at most three on one), each
    given a state and a plate (at most two asked of one plate, so that a third can pass
    through it; at most two steamed: what the steamer holds at once); not every ingredient
    may stay raw where it is."""
    if not MIN_INGREDIENTS <= ingredients <= MAX_INGREDIENTS:
        raise OptionError(f"Cooking problems have {MIN_INGREDIENTS} to {MAX_INGREDIENTS} "
                         f"ingredients, not {ingredients}")
    rng = np.random.default_rng([seed, ingredients, 15])
    names = INGREDIENT_COLOURS[:ingredients]
    while True:
        start = [str(START_PLATES[int(rng.integers(2))]) for _ in names]
        states = [str(STATES[int(rng.integers(len(STATES)))]) for _ in names]
        plates = [str(tuple(PLATES)[int(rng.integers(len(PLATES)))]) for _ in names]
        full = any(start.count(p) > PLATE_CAPACITY for p in START_PLATES) or any(
            plates.count(p) > GOAL_CAPACITY for p in PLATES) or \
            states.count("steamed") > STEAMED_AT_MOST
        idle = all(s == "raw" and a == b for s, a, b in zip(states, start, plates))
        if not full and not idle:
            return Task(tuple(zip(names, start)), tuple(zip(names, states, plates)))


@dataclass(frozen=True, slots=True)
class CookingProblem(SimulatedProblem[CookingScene]):
    """One problem's world, its surfaces and its PDDLStream problem, and the task they were
    built for."""

    task: Task


def build_world(ingredients: int, seed: int) -> tuple[World, CookingScene, Task]:
    """The scene of ``problem(ingredients, seed)``, both arms at home: what the planner,
    the camera and the executor use."""
    chosen = task(ingredients, seed)
    world = World()
    scene = build(world, chosen.start)
    for arm in ARMS:
        world.robot(arm).set_configuration(HOME)
    return world, scene, chosen


def surfaces() -> tuple[str, ...]:
    return (*PLATES, *POTS, *TABLE_AREAS, *LIDS)


def problem(ingredients: int = 2, seed: int = 0, motion_time: float | None = None
            ) -> CookingProblem:
    world, scene, chosen = build_world(ingredients, seed)
    streams = CookingStreams(world, scene, np.random.default_rng([seed, ingredients, 1]),
                             {arm: HOME for arm in ARMS}, motion_time=motion_time)
    init: list[tuple] = []
    for arm in ARMS:
        init += [("Arm", arm), ("HandEmpty", arm)]
    for s in surfaces():
        init.append(("Surface", s))
    init += [("Plate", p) for p in PLATES] + [("Pot", p) for p in POTS]
    init += [("Table", t) for t in TABLE_AREAS]
    init += [("Fryer", FRYER), ("Steamer", STEAMER)]
    for name, plate in chosen.start:
        pose = world.pose(name)
        init += [("Ingredient", name), ("Graspable", name), ("Raw", name),
                 ("Pose", name, pose), ("AtPose", name, pose), ("On", name, plate),
                 ("Supported", name, pose, plate)]
        init += [("Placeable", name, s) for s in (*PLATES, *POTS, *LIDS)]
    for lid, pot in LIDS.items():
        pose = world.pose(lid)
        init += [("Lid", lid), ("Graspable", lid), ("Pose", lid, pose), ("AtPose", lid, pose),
                 ("On", lid, pot), ("Supported", lid, pose, pot)]
        init += [("Placeable", lid, s) for s in surfaces() if s != lid]
    goal: list[tuple | str] = ["and"]
    for name, state, plate in chosen.goal:
        goal += [("On", name, plate), (state.capitalize(), name)]
    constant_map = {name: name for name, _ in chosen.start} | {s: s for s in surfaces()} | {
        arm: arm for arm in ARMS}
    pddl = PDDLProblem(DOMAIN_PDDL, constant_map, STREAM_PDDL, streams.stream_map(), init,
                       tuple(goal))
    return CookingProblem(world, scene, pddl, chosen)


#: The benchmark set: 30 problems sorted by size, (ingredients, seed): 2, 3, 4, 5
#: ingredients with 8, 8, 7, 7 seeds.
BENCHMARK: tuple[tuple[int, int], ...] = tuple(
    (n, seed) for n, count in ((2, 8), (3, 8), (4, 7), (5, 7)) for seed in range(count))


def benchmark_problem(index: int) -> PDDLProblem:
    """Problem ``index`` (0-29) of the benchmark set as a PDDLStream problem."""
    return problem(*entry(index)).pddl


def entry(index: int) -> tuple[int, int]:
    if not 0 <= index < len(BENCHMARK):
        raise OptionError(f"the Cooking benchmark set has problems 0 to {len(BENCHMARK) - 1}")
    return BENCHMARK[index]
