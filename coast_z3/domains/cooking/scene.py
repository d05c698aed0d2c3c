"""The Cooking scene: two Pandas side by side, each with a plate, a pot and a patch of table
for lids; a shared plate between them; both pots covered by lids; ingredients on the two
outer plates.

The arms face +x, ``left`` at +y and ``right`` at -y, 0.9 m apart. Each arm's own plate,
pot and table patch lie 0.45-0.6 m from its base and more than 1 m from the other's, out of
the Panda's reach (0.855 m); the middle plate is 0.67 m from both. Nothing here says so to
the planner: inverse kinematics finds it out.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ...sim.fixtures import add_lid, add_plate, add_pot, add_table
from ...sim.geometry import Pose
from ...sim.samplers import Region
from ...sim.world import World

ARMS = ("left", "right")
ARM_Y = 0.45
PLATE_DIAMETER, PLATE_THICKNESS = 0.26, 0.012
POT_DIAMETER, POT_HEIGHT, POT_WALL = 0.32, 0.06, 0.01
LID_DIAMETER, LID_THICKNESS, KNOB = 0.34, 0.01, (0.04, 0.04, 0.04)
INGREDIENT = (0.04, 0.04, 0.04)
#: where things stand, (x, y) on the table; the right side mirrors the left
PLATES = {"plate-left": (0.45, ARM_Y), "plate-middle": (0.50, 0.0),
          "plate-right": (0.45, -ARM_Y)}
POTS = {"pot-left": (0.45, ARM_Y + 0.40), "pot-right": (0.45, -ARM_Y - 0.40)}
LIDS = {"lid-left": "pot-left", "lid-right": "pot-right"}  # each lid starts on its pot
#: a patch of table beside each arm where a lid may be put down: (x, y) centre, half sizes
TABLE_AREAS = {"table-left": ((0.09, ARM_Y + 0.47), (0.02, 0.02)),
               "table-right": ((0.09, -ARM_Y - 0.47), (0.02, 0.02))}
SIDES = {"left": ("plate-left", "pot-left", "table-left"),
         "right": ("plate-right", "pot-right", "table-right")}
FRYER, STEAMER = "pot-left", "pot-right"
INGREDIENT_COLOURS = ("red", "green", "yellow", "orange", "purple")
#: the spots of up to three ingredients on a starting plate, from its centre: every two
#: 4 cm cubes at least 3.2 cm apart (their closest points), more than the finger room a
#: placement must leave (streams.FINGER_ROOM, 2.5 cm). The spots were 5 cm off centre, so the
#: two diagonal neighbours were only 1.4 cm apart: an ingredient picked from there could
#: never be put back (Cooking 28: "place orange at its start" failed on every sample)
SPOTS = ((0.0, 0.06), (0.0, -0.06), (-0.065, 0.0))


@dataclass(frozen=True, slots=True)
class CookingScene:
    ingredients: dict[str, str]  # ingredient -> the plate it starts on
    plates: tuple[str, ...]
    pots: tuple[str, ...]
    lids: dict[str, str]  # lid -> the surface it starts on
    table_areas: dict[str, Region]


def build(world: World, ingredients: Sequence[tuple[str, str]]) -> CookingScene:
    """Add the scene to ``world``: ``ingredients`` are (name, starting plate) pairs, each
    ingredient's name also its colour, at most three per plate."""
    add_table(world, size=(1.2, 2.4, 0.04), centre=(0.35, 0.0), colour="wood")
    for arm in ARMS:
        world.add_robot(arm, Pose((0.0, ARM_Y if arm == "left" else -ARM_Y, 0.0)))
    for name, (x, y) in PLATES.items():
        add_plate(world, name, PLATE_DIAMETER, (x, y, 0.0), PLATE_THICKNESS)
    for name, (x, y) in POTS.items():
        add_pot(world, name, POT_DIAMETER, POT_HEIGHT, (x, y, 0.0), POT_WALL)
    rim = POT_WALL + POT_HEIGHT
    for lid, pot in LIDS.items():
        x, y = POTS[pot]
        add_lid(world, lid, LID_DIAMETER, (x, y, rim + 0.001), LID_THICKNESS, KNOB)
    used: dict[str, int] = {}
    for name, plate in ingredients:
        k = used.get(plate, 0)
        if k >= len(SPOTS):
            raise ValueError(f"at most {len(SPOTS)} ingredients start on {plate}")
        used[plate] = k + 1
        x, y = PLATES[plate]
        dx, dy = SPOTS[k]
        world.add_box(name, INGREDIENT, (x + dx, y + dy, PLATE_THICKNESS
                                         + INGREDIENT[2] / 2 + 0.001), colour=name,
                      category="ingredient", mass=0.05)
    areas = {name: Region((x - hx, y - hy), (x + hx, y + hy), 0.0, "table")
             for name, ((x, y), (hx, hy)) in TABLE_AREAS.items()}
    return CookingScene(dict(ingredients), tuple(PLATES), tuple(POTS), dict(LIDS), areas)
