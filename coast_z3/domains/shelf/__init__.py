"""Shelf, the paper's first domain: blocks on a 4 x 3 grid of tiles in a shelf open on one side.

One Panda faces the shelf's open side (-x). The tiles are ``t<row><column>``: row 0 at the
open front, row 2 at the back, column 0 at -y (``coast_z3.sim.scenes.tile_centres``). The goal
is the red block on ``t11``, the middle row's second tile, which always has ``t01`` in front of
it. Walls and a roof let the hand in only straight from the front, so a block standing in
front of a tile blocks picking from it and placing onto it. The symbolic domain
(``domain.pddl``) does not know that; the streams (``streams.py``) find it out as IK and
collision failures, and ``reference_constraints.py``, hand-written, says it up front.

``problem(blocks, seed)`` builds a problem: the red block on a seeded back-row tile, the other
blocks on seeded tiles (the goal tile and the tiles in front of the red block included).
``BENCHMARK`` is the fixed set of 30 (3 to 8 blocks, 5 each, sorted by size), every one solved
with the reference file in ``benchmarks/shelf.py``'s committed run.
"""

from __future__ import annotations

import numpy as np

from ...errors import OptionError
from ...sim.scenes import COLUMNS, ROWS, ShelfScene, shelf_scene, tile_centres
from ...sim.world import World
from ...streams.language import PDDLProblem
from ..packaged import domain_files
from ..simulated import SimulatedProblem
from .streams import ShelfStreams

GOAL_TILE = "t11"
GOAL_BLOCK = "red"
ROOF_PART = 1  # the shelf body's part that is its roof (sim.scenes.build_shelf)
MIN_BLOCKS, MAX_BLOCKS = 3, 8
#: The arm's home: the hand level in front of the shelf at (0.32, 0, 0.50), pointing in.
#: Every pick and place starts and ends here. It is an IK solution of the same family as the
#: pre-grasp configurations, so the motions to them are short (RRT-Connect joins them
#: directly in ~15 ms); from the Panda's ready pose (hand pointing down) a motion carrying a
#: block took ~0.9 s.
HOME = (-0.052, -1.277, 0.163, -2.858, 2.846, 3.127, 1.237)


_FILES = domain_files(__package__)
DOMAIN_PDDL = _FILES.domain_pddl
STREAM_PDDL = _FILES.stream_pddl
GRASP_SPECIFICATION = _FILES.grasp_specification
#: the hand-written reference constraints file (not VLM output: a person wrote it)
REFERENCE_CONSTRAINTS = _FILES.reference_constraints
reference_constraints_path = _FILES.reference_constraints_path


def in_front() -> list[tuple[str, str]]:
    """``(front, tile)`` pairs: ``front`` lies between ``tile`` and the open side."""
    return [(f"t{r}{c}", f"t{s}{c}") for c in range(COLUMNS) for s in range(ROWS)
            for r in range(s)]


def layout(blocks: int, seed: int) -> tuple[str, ...]:
    """The tiles of ``red, b1, b2, ...``: red on a seeded back-row tile, the rest on seeded
    other tiles (the goal tile may be among them)."""
    if not MIN_BLOCKS <= blocks <= MAX_BLOCKS:
        raise OptionError(f"Shelf problems have {MIN_BLOCKS} to {MAX_BLOCKS} blocks, "
                         f"not {blocks}")
    rng = np.random.default_rng([seed, blocks])
    red = f"t{ROWS - 1}{int(rng.integers(COLUMNS))}"
    rest = [t for t in sorted(tile_centres()) if t != red]
    rng.shuffle(rest)
    return (red, *rest[:blocks - 1])


#: one problem's world, its tiles and its PDDLStream problem
ShelfProblem = SimulatedProblem[ShelfScene]


def build_world(blocks: int, seed: int) -> tuple[World, ShelfScene]:
    """The scene of ``problem(blocks, seed)`` with its tiles drawn and its roof left out of
    images (it still collides): what the planner, the camera and the executor use."""
    world, scene = shelf_scene(layout=layout(blocks, seed))
    pitch_x = 0.30 / ROWS
    pitch_y = 0.96 / COLUMNS
    for name, (x, y) in scene.tiles.items():
        row, column = int(name[1]), int(name[2])
        colour = "white" if (row + column) % 2 == 0 else "grey"
        world.add_marker(name, (pitch_x - 0.006, pitch_y - 0.006, 0.001),
                         (x, y, scene.floor_z + 0.0005), colour)
    world.set_part_visible("shelf", ROOF_PART, False)
    world.robot("panda").set_configuration(HOME)
    return world, scene


def problem(blocks: int = 4, seed: int = 0, motion_time: float | None = None) -> ShelfProblem:
    world, scene = build_world(blocks, seed)
    streams = ShelfStreams(world, scene, np.random.default_rng([seed, blocks, 1]),
                           motion_time=motion_time)
    init: list[tuple] = [("HandEmpty",)]
    taken = set(scene.blocks.values())
    for tile in sorted(scene.tiles):
        init.append(("Tile", tile))
        if tile not in taken:
            init.append(("Clear", tile))
    init += [("InFront", front, tile) for front, tile in in_front()]
    for block, tile in scene.blocks.items():
        pose = world.pose(block)
        init += [("Block", block), ("Pose", block, pose), ("AtPose", block, pose),
                 ("Supported", block, pose, tile), ("On", block, tile)]
    constant_map = {name: name for name in scene.blocks} | {t: t for t in scene.tiles}
    pddl = PDDLProblem(DOMAIN_PDDL, constant_map, STREAM_PDDL, streams.stream_map(), init,
                       ("On", GOAL_BLOCK, GOAL_TILE))
    return SimulatedProblem(world, scene, pddl)


#: The benchmark set: 30 problems sorted by size, (blocks, seed), 3..8 blocks, 5 seeds each.
BENCHMARK: tuple[tuple[int, int], ...] = tuple((3 + i // 5, i % 5) for i in range(30))


def benchmark_problem(index: int) -> PDDLProblem:
    """Problem ``index`` (0-29) of the benchmark set as a PDDLStream problem."""
    blocks, seed = entry(index)
    return problem(blocks, seed).pddl


def entry(index: int) -> tuple[int, int]:
    if not 0 <= index < len(BENCHMARK):
        raise OptionError(f"the Shelf benchmark set has problems 0 to {len(BENCHMARK) - 1}")
    return BENCHMARK[index]
