"""Furniture and kitchenware for the paper's scenes, built from box and cylinder parts.

Each builder adds one named body to a :class:`World` and returns its :class:`BodyInfo`. A
container is a floor and four walls (its inside is a placement region: :func:`inside`); a pot
is a round floor and a ring of wall segments, so that a lid can cover it and a ladle-sized
object fits in it; a plate is a thin disc; a lid is a movable disc with a knob on top; a box
lid (:func:`add_box_lid`) is an upside-down box with a knob that closes a container.
"""

from __future__ import annotations

import numpy as np

from ..errors import SimError
from .samplers import Region
from .world import BodyInfo, Part, World


def add_table(world: World, name: str = "table", size=(1.6, 1.6, 0.04), top_z: float = 0.0,
              centre=(0.3, 0.0), colour: str = "grey") -> BodyInfo:
    return world.add_box(name, size, (centre[0], centre[1], top_z - size[2] / 2), fixed=True,
                         category="table", colour=colour)


def add_container(world: World, name: str, inner=(0.24, 0.24, 0.10), position=(0.5, 0.0, 0.0),
                  wall: float = 0.01, colour: str = "grey") -> BodyInfo:
    """An open box: ``inner`` free space (x, y, wall height) above a floor ``wall`` thick;
    ``position`` is the centre of the floor's underside."""
    ix, iy, h = inner
    parts = [Part((ix + 2 * wall, iy + 2 * wall, wall), (0.0, 0.0, wall / 2)),
             Part((wall, iy, h), (ix / 2 + wall / 2, 0.0, wall + h / 2)),
             Part((wall, iy, h), (-ix / 2 - wall / 2, 0.0, wall + h / 2)),
             Part((ix + 2 * wall, wall, h), (0.0, iy / 2 + wall / 2, wall + h / 2)),
             Part((ix + 2 * wall, wall, h), (0.0, -iy / 2 - wall / 2, wall + h / 2))]
    return world.add_compound(name, parts, position, category="container", colour=colour)


def inside(world: World, container: str, inset: float = 0.0) -> Region:
    """The floor of a container (from :func:`add_container`) between its walls, or of a pot
    (:func:`add_pot`) within its ring, as a placement region; ``inset`` keeps that far from
    the walls. A pot's region is the square inscribed in its round floor (a rectangle is
    what a region is; a footprint inside the square is inside the ring)."""
    info = world.body(container)
    if info.category == "pot":
        floor = info.parts[0]
        x, y, _ = world.pose(container).position
        top = float(world.part_aabbs(container)[0][1][2])
        half = floor.size[0] / 2 / np.sqrt(2) - inset
        if half <= 0:
            raise SimError(f"an inset of {inset} m leaves nothing inside {container!r}")
        return Region((float(x - half), float(y - half)), (float(x + half), float(y + half)),
                      top, container)
    if info.category != "container" or len(info.parts) != 5:
        raise SimError(f"{container!r} is not a container made by add_container or a pot "
                       "made by add_pot")
    bottom, east, west, north, south = world.part_aabbs(container)
    return Region((float(west[1][0] + inset), float(south[1][1] + inset)),
                  (float(east[0][0] - inset), float(north[0][1] - inset)),
                  float(bottom[1][2]), container)


def add_pot(world: World, name: str, diameter: float = 0.2, height: float = 0.1,
            position=(0.5, 0.0, 0.0), wall: float = 0.01, segments: int = 12,
            colour: str = "grey") -> BodyInfo:
    """A round pot: a disc floor and ``segments`` wall boxes on a ring (fixed)."""
    radius = diameter / 2
    parts = [Part((diameter, diameter, wall), (0.0, 0.0, wall / 2), cylinder=True)]
    chord = 2 * radius * np.tan(np.pi / segments) + wall
    for k in range(segments):
        angle = 2 * np.pi * k / segments
        # wall boxes are axis-aligned in their part frame: approximate the ring by boxes
        # whose long side follows the ring where it is closest to an axis
        along_x = abs(np.cos(angle)) < abs(np.sin(angle))
        size = (chord, wall, height) if along_x else (wall, chord, height)
        centre = ((radius + wall / 2) * np.cos(angle), (radius + wall / 2) * np.sin(angle),
                  wall + height / 2)
        parts.append(Part((float(size[0]), float(size[1]), float(size[2])),
                          (float(centre[0]), float(centre[1]), float(centre[2]))))
    return world.add_compound(name, parts, position, category="pot", colour=colour)


def add_plate(world: World, name: str, diameter: float = 0.18, position=(0.5, 0.0, 0.0),
              thickness: float = 0.012, colour: str = "white") -> BodyInfo:
    return world.add_compound(name, [Part((diameter, diameter, thickness),
                                          (0.0, 0.0, thickness / 2), cylinder=True)],
                              position, category="plate", colour=colour)


def add_lid(world: World, name: str, diameter: float = 0.22, position=(0.5, 0.0, 0.1),
            thickness: float = 0.01, knob=(0.04, 0.04, 0.04), colour: str = "brown",
            mass: float = 0.3) -> BodyInfo:
    """A movable lid: a disc and a box knob on top to grasp it by."""
    parts = [Part((diameter, diameter, thickness), (0.0, 0.0, thickness / 2), cylinder=True),
             Part(tuple(knob), (0.0, 0.0, thickness + knob[2] / 2))]
    return world.add_compound(name, parts, position, category="lid", colour=colour,
                              fixed=False, mass=mass)


#: the parts of a box lid from :func:`add_box_lid`, in order
LID_PLATE, LID_KNOB = 0, 5


def add_box_lid(world: World, name: str, container: str, position=(0.5, -0.4, 0.0),
                skirt: float = 0.09, knob=(0.03, 0.04, 0.04), colour: str = "brown",
                mass: float = 0.4) -> BodyInfo:
    """A box lid for ``container`` (from :func:`add_container`): a plate the container's
    outer size, four skirt walls under it the container's walls' size in plan and ``skirt``
    tall, and a box knob on top to grasp it by (part :data:`LID_KNOB`). Closed, the skirt
    stands on the container's rim, so the closed box's inner height is the container's wall
    height plus ``skirt``. ``position`` is where the skirt's underside stands (upright, on
    the table). The body frame's origin is the skirt's underside centre."""
    info = world.body(container)
    if info.category != "container" or len(info.parts) != 5:
        raise SimError(f"{container!r} is not a container made by add_container")
    floor, east, west, north, south = info.parts
    wall = east.size[0]
    outer_x, outer_y, plate = floor.size[0], floor.size[1], floor.size[2]
    parts = [Part((outer_x, outer_y, plate), (0.0, 0.0, skirt + plate / 2)),
             Part((wall, east.size[1], skirt), (east.offset[0], 0.0, skirt / 2)),
             Part((wall, west.size[1], skirt), (west.offset[0], 0.0, skirt / 2)),
             Part((outer_x, wall, skirt), (0.0, north.offset[1], skirt / 2)),
             Part((outer_x, wall, skirt), (0.0, south.offset[1], skirt / 2)),
             Part(tuple(knob), (0.0, 0.0, skirt + plate + knob[2] / 2))]
    return world.add_compound(name, parts, position, category="lid", colour=colour,
                              fixed=False, mass=mass)


def closing_pose(world: World, lid: str, container: str, lift: float = 0.0):
    """Where ``lid`` (from :func:`add_box_lid`) closes ``container``: its skirt on the rim,
    ``lift`` above it (a placement margin)."""
    from .geometry import Pose

    info = world.body(container)
    pose = world.pose(container)
    rim = info.parts[1].offset[2] + info.parts[1].size[2] / 2  # a wall's top, body frame
    x, y, z = pose.position
    return Pose((float(x), float(y), float(z + rim + lift)), pose.orientation)
