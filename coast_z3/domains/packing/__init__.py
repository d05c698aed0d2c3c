"""Packing, the paper's second domain: pack slabs, big and small blocks into a box, close the lid.

One Panda; before it a box (``add_container``: 16 x 28 cm inside, 3 cm walls) and, on the
table, the items and the box's lid (``add_box_lid``: an upside-down box whose 9 cm skirt
stands on the box's rim, so the closed box is 12 cm tall inside). The hand comes from above
and its fingers close across an item's 6 cm width, so items stand in one row along the box's
28 cm length: three blocks (8 cm long) fit on the floor, four do not; a slab (26 cm long,
2.5 cm thick) takes the whole row. Under the lid a big block (7 cm) and a small one (4 cm)
stack, two big ones do not; on a slab only two small ones do. The symbolic domain
(``domain.pddl``) knows none of this; the streams (``streams.py``) find it out as placements
that do not fit, stacks that fall and a lid that collides, and ``reference_constraints.py``,
hand-written, says it up front.

``problem(kinds, seed)`` builds a problem from the items' kinds; ``composition(items, seed)``
draws the kinds of a benchmark problem (a slab or not, big or small blocks), keeping only
compositions that fit (:func:`fits`). ``BENCHMARK`` is the fixed set of 30 (3, 4, 5, 6 items
with 7, 8, 8, 7 problems, sorted by size), every one solved with the reference file in
``benchmarks/shelf.py --domain packing``'s committed run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import OptionError
from ...sim import fixtures
from ...sim.geometry import Pose
from ...sim.world import World
from ...streams.language import PDDLProblem
from ..packaged import domain_files
from ..simulated import SimulatedProblem

#: the box: inside 16 cm (x) by 28 cm (y), walls 3 cm tall and 1 cm thick, floor 1 cm
BOX_INNER = (0.16, 0.28, 0.03)
BOX_AT = (0.50, 0.0, 0.0)
WALL = 0.01
LID_SKIRT = 0.09  # closed, the box is 3 + 9 = 12 cm tall inside
LID_AT = (0.40, -0.42, 0.0)
#: item sizes (x across the hand's fingers, y along the box's row, z)
SIZES = {"slab": (0.06, 0.26, 0.025), "big": (0.06, 0.08, 0.07), "small": (0.06, 0.08, 0.04)}
COLOURS = {"slab": ("wood",), "big": ("blue", "green", "purple"),
           "small": ("yellow", "orange", "pink", "cyan", "red", "white")}
#: where blocks stand on the table (15 cm apart across the fingers: the hand is 21 cm wide
#: there) and where the slab lies
BLOCK_SLOTS = tuple((x, y) for y in (0.27, 0.40) for x in (0.35, 0.50, 0.65))
SLAB_SLOT = (0.66, -0.40)
MIN_ITEMS, MAX_ITEMS = 3, 6
ROW = 3  # blocks in a row on the floor or on a slab
#: The arm's home: the hand pointing down above the box's near edge, at (0.45, 0, 0.35),
#: fingers closing along x. Every action starts and ends here.
HOME = (0.559, -0.362, -0.513, -2.341, -0.194, 2.015, -0.628)


_FILES = domain_files(__package__)
DOMAIN_PDDL = _FILES.domain_pddl
STREAM_PDDL = _FILES.stream_pddl
GRASP_SPECIFICATION = _FILES.grasp_specification
#: the hand-written reference constraints file (not VLM output: a person wrote it)
REFERENCE_CONSTRAINTS = _FILES.reference_constraints
reference_constraints_path = _FILES.reference_constraints_path


def fits(kinds: tuple[str, ...]) -> bool:
    """Whether the items pack under the lid (what the geometry allows, worked out by hand
    from the sizes; the benchmark run with the reference file checks it): without a slab
    three columns of at most two blocks, at most one big block each; with one slab on the
    floor three columns on it, a big block alone or up to two small blocks."""
    slabs = kinds.count("slab")
    big, small = kinds.count("big"), kinds.count("small")
    if slabs > 1:
        return False
    if slabs == 0:
        return big + small <= 2 * ROW and big <= ROW
    return big + -(-small // 2) <= ROW


def composition(items: int, seed: int) -> tuple[str, ...]:
    """The kinds of a problem's items: a slab in about half the problems, blocks big or
    small, drawn from ``seed`` until they fit (:func:`fits`)."""
    if not MIN_ITEMS <= items <= MAX_ITEMS:
        raise OptionError(f"Packing problems have {MIN_ITEMS} to {MAX_ITEMS} items, not {items}")
    rng = np.random.default_rng([seed, items])
    while True:
        slab = bool(rng.random() < 0.5)
        blocks = tuple("big" if rng.random() < 0.4 else "small"
                       for _ in range(items - int(slab)))
        kinds = (("slab",) if slab else ()) + tuple(sorted(blocks))
        if fits(kinds):
            return kinds


def names(kinds: tuple[str, ...]) -> tuple[str, ...]:
    """``slab``, ``big1``, ``big2``, ``small1``, ...: the items' object names."""
    counts: dict[str, int] = {}
    out = []
    for kind in kinds:
        counts[kind] = counts.get(kind, 0) + 1
        out.append(kind if kind == "slab" else f"{kind}{counts[kind]}")
    return tuple(out)


@dataclass(frozen=True, slots=True)
class PackingScene:
    items: dict[str, str]  # item -> kind
    box: str = "box"
    lid: str = "lid"

    @property
    def floor_z(self) -> float:
        return BOX_AT[2] + WALL


#: one problem's world, its items and box and its PDDLStream problem
PackingProblem = SimulatedProblem[PackingScene]


def build_world(kinds: tuple[str, ...], seed: int) -> tuple[World, PackingScene]:
    """The scene: table, box, lid, the items on seeded table slots, the arm at home."""
    if not MIN_ITEMS <= len(kinds) <= MAX_ITEMS or not fits(kinds):
        raise OptionError(f"not a Packing problem: {kinds}")
    world = World()
    world.add_robot("panda", Pose((0.0, 0.0, 0.0)))
    fixtures.add_table(world)
    fixtures.add_container(world, "box", inner=BOX_INNER, position=BOX_AT, wall=WALL)
    fixtures.add_box_lid(world, "lid", "box", position=LID_AT, skirt=LID_SKIRT)
    rng = np.random.default_rng([seed, len(kinds), 2])
    slots = [BLOCK_SLOTS[int(i)] for i in rng.permutation(len(BLOCK_SLOTS))]
    items: dict[str, str] = {}
    used: dict[str, int] = {}
    for kind, name in zip(kinds, names(kinds)):
        size = SIZES[kind]
        x, y = SLAB_SLOT if kind == "slab" else slots.pop()
        colour = COLOURS[kind][used.get(kind, 0) % len(COLOURS[kind])]
        used[kind] = used.get(kind, 0) + 1
        world.add_box(name, size, (x, y, size[2] / 2 + 0.001), colour=colour,
                      category=kind if kind == "slab" else f"{kind} block")
        items[name] = kind
    world.robot("panda").set_configuration(HOME)
    return world, PackingScene(items)


def problem(kinds: tuple[str, ...], seed: int = 0) -> PackingProblem:
    from .streams import PackingStreams

    world, scene = build_world(kinds, seed)
    streams = PackingStreams(world, scene, np.random.default_rng([seed, len(kinds), 1]))
    init: list[tuple] = [("HandEmpty",), ("Open",)]
    for name in (*scene.items, scene.lid):
        pose = world.pose(name)
        init += [("Movable", name), ("Pose", name, pose), ("AtPose", name, pose),
                 ("OnTable", name)]
    init.append(("Lid", scene.lid))
    for name, kind in scene.items.items():
        init.append(("Item", name))
        if kind == "slab":
            init.append(("Slab", name))
        else:
            init += [("Block", name), ("BigBlock" if kind == "big" else "SmallBlock", name)]
    goal = ("and", *[("Inside", name) for name in scene.items], ("Closed",))
    constant_map = {name: name for name in (*scene.items, scene.lid)}
    pddl = PDDLProblem(DOMAIN_PDDL, constant_map, STREAM_PDDL, streams.stream_map(), init,
                       goal)
    return SimulatedProblem(world, scene, pddl)


def _benchmark() -> tuple[tuple[tuple[str, ...], int], ...]:
    entries = []
    for items, count in zip(range(MIN_ITEMS, MAX_ITEMS + 1), (7, 8, 8, 7)):
        entries += [(composition(items, seed), seed) for seed in range(count)]
    return tuple(entries)


#: The benchmark set: 30 problems sorted by size, (kinds, seed): 3, 4, 5, 6 items with 7, 8,
#: 8, 7 problems.
BENCHMARK: tuple[tuple[tuple[str, ...], int], ...] = _benchmark()


def benchmark_problem(index: int) -> PDDLProblem:
    """Problem ``index`` (0-29) of the benchmark set as a PDDLStream problem."""
    kinds, seed = entry(index)
    return problem(kinds, seed).pddl


def entry(index: int) -> tuple[tuple[str, ...], int]:
    if not 0 <= index < len(BENCHMARK):
        raise OptionError(f"the Packing benchmark set has problems 0 to {len(BENCHMARK) - 1}")
    return BENCHMARK[index]
