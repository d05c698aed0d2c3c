"""What the VLM sees of a Packing problem: the rendered scene with each object labelled, and
the same scene as text.

The camera looks down on the table from beyond the box, facing the robot, so the box's
floor, the lid and every item on the table show (from low down the box's walls would hide its
floor). The picture has the arm tucked up and back (:data:`PICTURE_ARM`): at home its hand is
above the box and hides it; the grasp text says where home is.
"""

from __future__ import annotations

from ...sim.images import draw_label, png_bytes, render_image
from ...sim.world import Camera, World
from . import BOX_INNER, LID_SKIRT, SIZES, build_world

CAMERA = Camera(target=(0.52, 0.0, 0.0), distance=1.05, yaw=90.0, pitch=-62.0)
SMALL_CAMERA = Camera(target=(0.52, 0.0, 0.0), distance=1.05, yaw=90.0, pitch=-62.0,
                      width=320, height=240)
PICTURE_ARM = (0.0, -1.2, 0.0, -2.9, 0.0, 1.9, 0.785)


def label_objects(world: World, camera: Camera, image, names):
    """``image`` (a PIL image of ``camera``'s render) with each object's name on its top."""
    from PIL import ImageDraw

    draw = ImageDraw.Draw(image)
    for name in names:
        low, high = world.bounds(name)
        centre = ((low[0] + high[0]) / 2, (low[1] + high[1]) / 2, float(high[2]))
        draw_label(draw, world.project(camera, centre), name)
    return image


def render_png(kinds: tuple[str, ...], seed: int) -> bytes:
    world, scene = build_world(kinds, seed)
    with world:
        world.robot("panda").set_configuration(PICTURE_ARM)
        return png_bytes(label_objects(world, CAMERA, render_image(world, CAMERA),
                                       [*scene.items, scene.lid, scene.box]))


def describe(kinds: tuple[str, ...], seed: int) -> str:
    """The scene as text: the world's bodies (``World.describe``), then the box's inside
    and the items' kinds."""
    world, scene = build_world(kinds, seed)
    try:
        ix, iy, wall = BOX_INNER
        lines = [world.describe(),
                 f"The box is open: inside {ix:.2f} m (x) by {iy:.2f} m (y), walls {wall:.2f} m "
                 f"tall; the lid's skirt ({LID_SKIRT:.2f} m) stands on the walls, so the "
                 f"closed box is {wall + LID_SKIRT:.2f} m tall inside.",
                 "Items (x by y by z, metres):"]
        for name, kind in scene.items.items():
            size = " x ".join(f"{s:.3f}" for s in SIZES[kind])
            lines.append(f"  {name}: {kind if kind == 'slab' else kind + ' block'}, {size}")
        lines.append("Goal: every item inside the box and the lid on it.")
        return "\n".join(lines)
    finally:
        world.close()
