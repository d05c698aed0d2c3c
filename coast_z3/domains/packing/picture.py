"""What the VLM sees of a Packing problem: the rendered scene with each object labelled, and
the same scene as text.

The camera looks down on the table from beyond the box, facing the robot, so the box's
floor, the lid and every item on the table show (from low down the box's walls would hide its
floor). The picture has the arm tucked up and back (:data:`PICTURE_ARM`): at home its hand is
above the box and hides it; the grasp text says where home is.
"""

from __future__ import annotations

import io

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
        u, v = world.project(camera, centre)
        box = draw.textbbox((0, 0), name)
        w, h = box[2] - box[0], box[3] - box[1]
        draw.rectangle((u - w / 2 - 2, v - h / 2 - 2, u + w / 2 + 2, v + h / 2 + 2),
                       fill=(255, 255, 255))
        draw.text((u - w / 2, v - h / 2 - box[1]), name, fill=(0, 0, 0))
    return image


def render_png(kinds: tuple[str, ...], seed: int) -> bytes:
    from PIL import Image

    world, scene = build_world(kinds, seed)
    world.robot("panda").set_configuration(PICTURE_ARM)
    try:
        image = label_objects(world, CAMERA, Image.fromarray(world.render(CAMERA)),
                              [*scene.items, scene.lid, scene.box])
    finally:
        world.close()
    buffer = io.BytesIO()
    image.save(buffer, format="PNG")
    return buffer.getvalue()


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
