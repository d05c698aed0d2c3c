"""Seeded scenes built on :class:`World`: the shelf-like scene of the motion benchmark and
the demo render, with a camera preset that shows every object.

``shelf_scene`` is a shelf open towards the robot (the -x side) with a grid of tiles on its
floor, 4 across (y) and 3 deep (x); blocks stand on tiles, the red one at the back when
``boxed`` so that the blocks in front must move first. The Shelf domain builds on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .geometry import Pose
from .world import Camera, Part, World

SHELF_FRONT = 0.42  # x of the open side
SHELF_DEPTH, SHELF_WIDTH, SHELF_HEIGHT, BOARD = 0.30, 0.96, 0.30, 0.02
FLOOR_Z = 0.30  # top of the stand the shelf sits on (every tile reachable from the front)
COLUMNS, ROWS = 4, 3
BLOCK = (0.05, 0.05, 0.10)
SHELF_CAMERA = Camera(target=(0.45, 0.0, 0.35), distance=1.6, yaw=-60.0, pitch=-28.0)


@dataclass(frozen=True, slots=True)
class ShelfScene:
    tiles: dict[str, tuple[float, float]]  # tile name -> (x, y) centre on the shelf floor
    blocks: dict[str, str]  # block -> tile it starts on
    floor_z: float  # the top of the shelf floor
    camera: Camera = SHELF_CAMERA


def tile_centres() -> dict[str, tuple[float, float]]:
    """``t<row><column>``: row 0 at the front (near the robot), column 0 at -y."""
    pitch_x = SHELF_DEPTH / ROWS
    pitch_y = SHELF_WIDTH / COLUMNS
    return {f"t{row}{col}": (SHELF_FRONT + pitch_x * (row + 0.5),
                             -SHELF_WIDTH / 2 + pitch_y * (col + 0.5))
            for row in range(ROWS) for col in range(COLUMNS)}


def build_shelf(world: World) -> float:
    """The table, the stand and the shelf (one compound body); returns the floor height."""
    world.add_box("table", (1.6, 1.6, 0.04), (0.3, 0.0, -0.02), fixed=True, category="table",
                  colour="grey")
    world.add_box("stand", (SHELF_DEPTH, SHELF_WIDTH + 2 * BOARD, FLOOR_Z - BOARD),
                  (SHELF_FRONT + SHELF_DEPTH / 2, 0.0, (FLOOR_Z - BOARD) / 2), fixed=True,
                  category="table", colour="brown")
    d, w, h, t = SHELF_DEPTH, SHELF_WIDTH, SHELF_HEIGHT, BOARD
    parts = [Part((d, w + 2 * t, t), (d / 2, 0.0, -t / 2)),            # floor
             Part((d, w + 2 * t, t), (d / 2, 0.0, h + t / 2)),         # top
             Part((t, w + 2 * t, h), (d + t / 2, 0.0, h / 2)),         # back wall
             Part((d, t, h), (d / 2, w / 2 + t / 2, h / 2)),           # side walls
             Part((d, t, h), (d / 2, -w / 2 - t / 2, h / 2))]
    world.add_compound("shelf", parts, (SHELF_FRONT, 0.0, FLOOR_Z), category="shelf",
                       colour="wood")
    return FLOOR_Z


def shelf_scene(blocks: int = 6, seed: int = 0, boxed: bool = True,
                world: World | None = None, layout: Sequence[str] | None = None
                ) -> tuple[World, ShelfScene]:
    """A Panda before the shelf with ``blocks`` blocks on seeded tiles (1 <= blocks <= 12);
    with ``boxed`` the red block is at the back and every tile in front of it is taken.
    ``layout`` gives the tiles instead (red first, then ``b1``, ``b2``, ...): a domain's own
    problem generator chooses them."""
    if layout is not None:
        blocks = len(layout)
        unknown = sorted(set(layout) - set(tile_centres()))
        if unknown or len(set(layout)) != len(layout):
            raise ValueError(f"a layout names distinct tiles of {sorted(tile_centres())}, "
                             f"got {list(layout)}")
    if not 1 <= blocks <= COLUMNS * ROWS:
        raise ValueError(f"the shelf holds 1 to {COLUMNS * ROWS} blocks")
    rng = np.random.default_rng(seed)
    world = world or World()
    world.add_robot("panda", Pose((0.0, 0.0, 0.0)))
    floor = build_shelf(world)
    tiles = tile_centres()
    names = sorted(tiles)
    chosen: list[str] = []
    if layout is not None:
        chosen = list(layout)
    elif boxed:
        column = int(rng.integers(COLUMNS))
        chosen = [f"t{ROWS - 1}{column}"] + [f"t{row}{column}" for row in range(ROWS - 1)]
    rest = [t for t in names if t not in chosen]
    rng.shuffle(rest)
    chosen = (chosen + rest)[:blocks]
    colours = ("blue", "green", "yellow", "purple", "orange", "cyan", "pink", "brown")
    placed: dict[str, str] = {}
    for i, tile in enumerate(chosen):
        name = "red" if i == 0 else f"b{i}"
        x, y = tiles[tile]
        world.add_box(name, BLOCK, (x, y, floor + BLOCK[2] / 2 + 0.001),
                      colour="red" if i == 0 else colours[(i - 1) % len(colours)])
        placed[name] = tile
    return world, ShelfScene(tiles, placed, floor)


def demo_scene(index: int) -> tuple[World, ShelfScene]:
    """Scene ``index`` (0-29) of the demo set: 3 + index // 5 blocks, seed index % 5, boxed
    red block; what ``coast-z3 render --domain shelf-demo`` draws."""
    if not 0 <= index < 30:
        raise ValueError("the shelf demo set has scenes 0 to 29")
    return shelf_scene(3 + index // 5, seed=index % 5, boxed=True)
