"""What the VLM sees of a Shelf problem: the rendered scene with the tiles labelled, and the
same scene as text.

The camera looks down into the shelf from above its open side, with the roof left out of the
image (it still collides; the grasp text says it is there): from the front, blocks hide the
ones behind them and the arm hides the middle columns, which the issue's first render did.
Tile names are drawn next to each tile's front edge, where no block covers them.
"""

from __future__ import annotations

from ...sim.images import draw_label, png_bytes, render_image
from ...sim.world import Camera, World
from . import GOAL_BLOCK, GOAL_TILE, build_world

CAMERA = Camera(target=(0.57, 0.0, 0.30), distance=0.95, yaw=-90.0, pitch=-80.0)
SMALL_CAMERA = Camera(target=(0.57, 0.0, 0.30), distance=0.95, yaw=-90.0, pitch=-80.0,
                      width=320, height=240)


def label_tiles(world: World, camera: Camera, image, tiles: dict[str, tuple[float, float]],
                floor_z: float):
    """``image`` (a PIL image of ``camera``'s render) with each tile's name drawn on it."""
    from PIL import ImageDraw

    draw = ImageDraw.Draw(image)
    for name, (x, y) in tiles.items():
        draw_label(draw, world.project(camera, (x - 0.042, y, floor_z)),
                   name + (" (goal)" if name == GOAL_TILE else ""))
    return image


def scene_image(world: World, tiles, floor_z: float, camera: Camera = CAMERA):
    return label_tiles(world, camera, render_image(world, camera), tiles, floor_z)


def render_png(blocks: int, seed: int) -> bytes:
    world, scene = build_world(blocks, seed)
    with world:
        return png_bytes(scene_image(world, scene.tiles, scene.floor_z))


def describe(blocks: int, seed: int) -> str:
    """The scene as text: the world's bodies (``World.describe``), then the tiles with
    where they are and what stands on them."""
    world, scene = build_world(blocks, seed)
    try:
        lines = [world.describe(), "Tiles (t<row><column>; row 0 at the open front, row 2 at "
                 "the back wall; column 0 at -y), centres on the shelf floor at z "
                 f"{scene.floor_z:.3f}:"]
        on = {tile: block for block, tile in scene.blocks.items()}
        for name, (x, y) in sorted(scene.tiles.items()):
            what = f"{on[name]} stands on it" if name in on else "free"
            goal = " (goal tile)" if name == GOAL_TILE else ""
            lines.append(f"  {name}{goal}: centre ({x:.3f}, {y:.3f}), {what}")
        lines.append(f"Goal: {GOAL_BLOCK} on {GOAL_TILE}. The shelf's roof is left out of the "
                     "picture; it is there.")
        return "\n".join(lines)
    finally:
        world.close()
