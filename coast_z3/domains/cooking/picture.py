"""What the VLM sees of a Cooking problem: the rendered kitchen with its surfaces labelled,
and the same scene as text.

The camera looks down at the table from its far side (+x), facing the arms: from behind them
their hands, at home above the plates, hid the pots. So the left arm (+y) is on the image's
right. Both arms, both pots under their lids, the three plates and every ingredient on them
show; the two patches of table where a lid may go are drawn as white squares.
"""

from __future__ import annotations

from ...sim.images import draw_label, png_bytes, render_image
from ...sim.world import Camera, World
from . import build_world
from .scene import FRYER, LIDS, PLATES, POTS, STEAMER, TABLE_AREAS

CAMERA = Camera(target=(0.35, 0.0, 0.05), distance=1.5, yaw=90.0, pitch=-55.0)
SMALL_CAMERA = Camera(target=(0.35, 0.0, 0.05), distance=1.5, yaw=90.0, pitch=-55.0,
                      width=320, height=240)
#: where each label goes, from its surface's centre (metres: +x is further from the arms)
LABEL_OFFSET = 0.13


def label(world: World, camera: Camera, image):
    """``image`` (a PIL image of ``camera``'s render) with each surface's name on it."""
    from PIL import ImageDraw

    draw = ImageDraw.Draw(image)
    names = {**{p: p for p in PLATES}, FRYER: f"{FRYER} (fries)",
             STEAMER: f"{STEAMER} (steams)"}
    spots = {name: (x, y) for name, (x, y) in {**PLATES, **POTS}.items()}
    spots.update({name: centre for name, (centre, _) in TABLE_AREAS.items()})
    names.update({t: t for t in TABLE_AREAS})
    for name, (x, y) in spots.items():
        draw_label(draw, world.project(camera, (x + LABEL_OFFSET, y, 0.0)), names[name])
    return image


def _mark_tables(world: World) -> None:
    for name, ((x, y), _) in TABLE_AREAS.items():
        world.add_marker(name, (0.34, 0.34, 0.001), (x, y, 0.0005), "white")


def render_png(ingredients: int, seed: int) -> bytes:
    world, _scene, _task = build_world(ingredients, seed)
    with world:
        _mark_tables(world)
        return png_bytes(label(world, CAMERA, render_image(world, CAMERA)))


def describe(ingredients: int, seed: int) -> str:
    """The scene as text: the arms and bodies (``World.describe``: each with its colour),
    the surfaces with what lies on them, the table patches, and the goal."""
    world, scene, task = build_world(ingredients, seed)
    try:
        lines = [world.describe(),
                 "Arms: left at +y, right at -y, both facing +x, each at its home "
                 "configuration (hand down, 0.5 m above the table in front of its base).",
                 f"{FRYER} fries an ingredient put into it; {STEAMER} steams every "
                 "ingredient inside it when a lid is put on it.",
                 "Patches of table where a lid may be put down (ingredients may not go on "
                 "the table):"]
        for name, ((x, y), (hx, _hy)) in TABLE_AREAS.items():
            lines.append(f"  {name}: centre ({x:.3f}, {y:.3f}), the lid's centre within "
                         f"{hx:.3f} m of it")
        on: dict[str, list[str]] = {}
        for name, plate in scene.ingredients.items():
            on.setdefault(plate, []).append(name)
        for lid, pot in LIDS.items():
            on.setdefault(pot, []).append(lid)
        lines.append("What lies where:")
        for surface in (*PLATES, *POTS):
            things = ", ".join(sorted(on.get(surface, []))) or "nothing"
            lines.append(f"  {surface}: {things}")
        goal = "; ".join(f"{name} {state} on {plate}" for name, state, plate in task.goal)
        lines.append(f"Goal: {goal}.")
        return "\n".join(lines)
    finally:
        world.close()
