"""Grasps of boxes and placements of boxes: on a surface, inside a container, on a block.

A :class:`Grasp` is the tool's pose in the object's frame, with the approach direction (the
tool's z axis: from the gripper into the object) and a pre-grasp distance back along it.
:func:`box_grasps` come from the faces the fingers can span (the Panda opens 8 cm), two finger
orientations each; ``allowed`` keeps only approaches within ``tolerance`` of the given world
directions, e.g. ``[(1, 0, 0)]`` for a shelf open towards -x (the gripper moves in +x).
:func:`top_grasps` hold a box, or one box part of a compound body (a lid's knob), from above
near its top face (a slab thinner than the fingertips' reach below the tool point).
Placements sample the footprint uniformly inside a region of a support's top surface, with a
yaw from ``yaws``, and keep only poses that are clear of every other body.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from ..errors import SimError
from .geometry import Pose, Vec3, matrix_pose, matrix_quat, multiply
from .world import World

MAX_OPENING = 0.08  # the Panda's finger span


@dataclass(frozen=True, slots=True)
class Grasp:
    body: str
    tool_in_body: Pose  # the tool frame in the object frame
    approach_local: Vec3  # approach direction in the object frame (tool z)
    pregrasp: float = 0.08  # metres back along the approach

    def tool_pose(self, body_pose: Pose) -> Pose:
        return multiply(body_pose, self.tool_in_body)

    def pregrasp_pose(self, body_pose: Pose) -> Pose:
        back = Pose((0.0, 0.0, -self.pregrasp))
        return multiply(self.tool_pose(body_pose), back)

    def approach(self, body_pose: Pose) -> np.ndarray:
        return body_pose.matrix()[:3, :3] @ np.array(self.approach_local)


def box_grasps(world: World, body: str, *, allowed: Sequence[Vec3] | None = None,
               tolerance_deg: float = 30.0, depth: float = 0.0, pregrasp: float = 0.08,
               pose: Pose | None = None, part: int | None = None) -> list[Grasp]:
    """Every box grasp of ``body`` whose approach (at ``pose``, default its current pose)
    is within ``tolerance_deg`` of one of the ``allowed`` world directions (all if None).
    ``depth`` moves the tool point from the centre back towards the approached face.
    ``part`` grasps one box part of a compound body (a lid by its knob): the grasps of that
    box where it sits in the body's frame."""
    info = world.body(body)
    if part is None and len(info.parts) != 1:
        raise SimError(f"{body!r} is not a box (it has {len(info.parts)} parts); "
                       "name the part to grasp")
    if part is not None and not 0 <= part < len(info.parts):
        raise SimError(f"{body!r} has parts 0 to {len(info.parts) - 1}, not {part}")
    chosen = info.parts[0 if part is None else part]
    if chosen.cylinder:
        raise SimError(f"part {part} of {body!r} is a cylinder, not a box")
    size = np.array(chosen.size)
    part_offset = np.array(chosen.offset)
    pose = world.pose(body) if pose is None else pose
    rotation = pose.matrix()[:3, :3]
    grasps: list[Grasp] = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            approach = np.zeros(3)
            approach[axis] = sign
            world_direction = rotation @ approach
            if allowed is not None and not any(
                    np.degrees(np.arccos(np.clip(world_direction @ (np.array(d)
                                                                    / np.linalg.norm(d)),
                                                 -1, 1))) <= tolerance_deg for d in allowed):
                continue
            for finger in range(3):
                if finger == axis or size[finger] > MAX_OPENING:
                    continue
                for flip in (1.0, -1.0):
                    y = np.zeros(3)
                    y[finger] = flip
                    z = approach
                    x = np.cross(y, z)
                    frame = np.eye(4)
                    frame[:3, :3] = np.column_stack([x, y, z])
                    centre_offset = -approach * max(0.0, size[axis] / 2 - depth) \
                        if depth else np.zeros(3)
                    frame[:3, 3] = centre_offset + part_offset
                    grasps.append(Grasp(body, matrix_pose(frame), (float(approach[0]),
                                        float(approach[1]), float(approach[2])), pregrasp))
    return grasps


def top_grasps(world: World, body: str, *, part: int | None = None, below_top: float = 0.01,
               finger_axes: Sequence[int] = (0, 1), pregrasp: float = 0.08) -> list[Grasp]:
    """Grasps from above of box ``body``, or of one box ``part`` of a compound body (a lid's
    knob): the tool points down the body's -z with its point ``below_top`` under the part's
    top face, the fingers closing along a body axis of ``finger_axes`` that the hand spans.
    Why not :func:`box_grasps`: its tool point is the body's centre, and the Panda's
    fingertips reach 1.1 cm below the tool point, so on a slab thinner than about 3 cm they
    would go through the surface it lies on; a grasp near the top face holds a slab (and a
    knob) by the band the fingers reach. The body frame is the upright one (z up)."""
    info = world.body(body)
    if part is None:
        if len(info.parts) != 1:
            raise SimError(f"{body!r} has {len(info.parts)} parts: name the part to grasp")
        part = 0
    if not 0 <= part < len(info.parts):
        raise SimError(f"{body!r} has parts 0 to {len(info.parts) - 1}, not {part}")
    box = info.parts[part]
    if box.cylinder:
        raise SimError(f"part {part} of {body!r} is a cylinder, not a box")
    size = np.array(box.size)
    if not 0.0 <= below_top <= size[2]:
        raise SimError(f"below_top {below_top} is outside the part's height {size[2]}")
    grasps: list[Grasp] = []
    z = np.array([0.0, 0.0, -1.0])
    for finger in finger_axes:
        if finger not in (0, 1) or size[finger] > MAX_OPENING:
            continue
        for flip in (1.0, -1.0):
            y = np.zeros(3)
            y[finger] = flip
            frame = np.eye(4)
            frame[:3, :3] = np.column_stack([np.cross(y, z), y, z])
            frame[:3, 3] = np.add(box.offset, (0.0, 0.0, size[2] / 2 - below_top))
            grasps.append(Grasp(body, matrix_pose(frame), tuple(z), pregrasp))
    return grasps


@dataclass(frozen=True, slots=True)
class Region:
    """A rectangle on a horizontal surface at height ``z``: where footprints may go."""

    low: tuple[float, float]
    high: tuple[float, float]
    z: float
    support: str | None = None  # the body the surface belongs to (contact with it is fine)

    @staticmethod
    def top_of(world: World, body: str, part: int | None = None, inset: float = 0.0) -> Region:
        """The top face of ``body`` (of its ``part``, default the highest one)."""
        boxes = world.part_aabbs(body)
        if part is None:
            part = int(np.argmax([high[2] for _, high in boxes]))
        low, high = boxes[part]
        return Region((float(low[0] + inset), float(low[1] + inset)),
                      (float(high[0] - inset), float(high[1] - inset)), float(high[2]), body)


def _clear(world: World, body: str, margin: float, ignore: set[str],
           support: str | None, clearance: dict[str, float] | None = None) -> bool:
    """No body within ``margin`` of ``body`` (within ``clearance[category]`` of a body of
    that category); the support may touch it, not go into it."""
    info = world.body(body)
    for other, other_info in world.bodies.items():
        if other == body or other in ignore:
            continue
        distance = -margin if other == support else max(
            margin, (clearance or {}).get(other_info.category, margin))
        if pb.getClosestPoints(info.id, other_info.id, distance,
                               physicsClientId=world.client):
            return False
    for robot in world.robots.values():
        if pb.getClosestPoints(info.id, robot.id, margin, physicsClientId=world.client):
            return False
    return True


def is_clear(world: World, body: str, margin: float, *, ignore: Sequence[str] = (),
             support: str | None = None) -> bool:
    """``body`` where it is now keeps ``margin`` from every other body and robot (but
    ``ignore``); ``support`` may touch it (not go into it by more than ``margin``)."""
    return _clear(world, body, margin, set(ignore), support)


def sample_placements(world: World, body: str, region: Region, rng: np.random.Generator, *,
                      yaws: Sequence[float] = (0.0, np.pi / 2), margin: float = 0.002,
                      attempts: int = 50, ignore: Sequence[str] = (),
                      clearance: dict[str, float] | None = None) -> Iterator[Pose | None]:
    """Stable, collision-free poses of ``body`` (a box, or a compound body by the bounds of
    its parts) resting on ``region``: yields until the
    ``attempts`` of one call run out (then yields None once, PDDLStream's "nothing this
    time"), and so on forever. ``clearance`` keeps that far from bodies of a category (room
    for the fingers between ingredients). Leaves the world as it was."""
    low_local, high_local = local_bounds(world, body)
    size = high_local - low_local
    centre_xy = (low_local[:2] + high_local[:2]) / 2  # the footprint's centre, body frame
    skip = set(ignore)
    while True:
        found = None
        with world.preserved():
            for _ in range(attempts):
                yaw = float(yaws[int(rng.integers(len(yaws)))]) if yaws else float(
                    rng.uniform(-np.pi, np.pi))
                c, s = abs(np.cos(yaw)), abs(np.sin(yaw))
                half = np.array([c * size[0] + s * size[1], s * size[0] + c * size[1]]) / 2
                low = np.array(region.low) + half
                high = np.array(region.high) - half
                if np.any(high < low):
                    break  # the region is too small for the footprint
                xy = rng.uniform(low, high)
                rotation = np.array([[np.cos(yaw), -np.sin(yaw), 0],
                                     [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
                xy = xy - rotation[:2, :2] @ centre_xy
                pose = Pose((float(xy[0]), float(xy[1]), region.z - low_local[2] + margin),
                            matrix_quat(rotation))
                world.set_pose(body, pose)
                if _clear(world, body, margin, skip, region.support, clearance):
                    found = pose.rounded(5)
                    break
        yield found


def packed_placements(world: World, body: str, region: Region, rng: np.random.Generator, *,
                      axis: int = 1, centre: float | None = None, gap: float = 0.006,
                      end_gap: float | None = None, margin: float = 0.002,
                      random_tries: int = 20,
                      ignore: Sequence[str] = ()) -> Iterator[Pose | None]:
    """Poses of upright box ``body`` (yaw 0) resting on ``region``, tried in the order a
    person packs a row: at ``centre`` along ``axis`` (default the region's middle), flush
    with the region's two ends (``end_gap`` from them, default ``gap``: a container's walls),
    flush (``gap`` apart) with each body already in the row,
    then ``random_tries`` uniform draws; across ``axis`` the footprint is centred in the
    region. The footprint may reach past the region's ends along ``axis`` only when the
    region is shorter than it (a block on a block of its own length): stability is then a
    physics question (:mod:`.stability`), not this sampler's. Yields each clear pose once,
    then None (PDDLStream's "nothing this time") at the end of every pass."""
    info = world.body(body)
    size = np.array(info.size)
    other = 1 - axis
    half = size[:2] / 2
    low, high = np.array(region.low, dtype=float), np.array(region.high, dtype=float)
    end = gap if end_gap is None else end_gap
    lo = low[axis] + half[axis] + end
    hi = high[axis] - half[axis] - end
    if hi < lo:
        lo = hi = (low[axis] + high[axis]) / 2
    across = (low[other] + high[other]) / 2
    z = region.z + size[2] / 2 + margin
    skip = set(ignore) | {body}
    while True:
        found: list[Pose] = []
        with world.preserved():  # the pass's poses first: the world is restored before a yield
            candidates = [(lo + hi) / 2 if centre is None else float(np.clip(centre, lo, hi)),
                          lo, hi]
            for name in world.bodies:
                if name in skip or name == region.support:
                    continue
                b_low, b_high = world.bounds(name)
                if b_high[2] <= region.z + 1e-6 or b_low[2] >= z + size[2] / 2:
                    continue  # not in this layer
                candidates += [b_high[axis] + gap + half[axis], b_low[axis] - gap - half[axis]]
            candidates += list(rng.uniform(lo, hi, size=random_tries)) if hi > lo else []
            seen: set[float] = set()
            for value in candidates:
                value = round(float(value), 5)
                if value in seen or not lo - 1e-9 <= value <= hi + 1e-9:
                    continue
                seen.add(value)
                position = [0.0, 0.0, z]
                position[axis], position[other] = value, across
                pose = Pose(tuple(position), (0.0, 0.0, 0.0, 1.0)).rounded(5)
                world.set_pose(body, pose)
                if _clear(world, body, margin, set(ignore), region.support):
                    found.append(pose)
        yield from found
        yield None


def local_bounds(world: World, body: str) -> tuple[np.ndarray, np.ndarray]:
    """The bounds of ``body``'s parts in its own frame (a box centred on its origin: minus
    and plus half its size; a lid's origin is the bottom of its disc): what a placement
    needs to rest the body's bottom on a surface."""
    parts = world.body(body).parts
    low = np.min([np.subtract(p.offset, np.divide(p.size, 2)) for p in parts], axis=0)
    high = np.max([np.add(p.offset, np.divide(p.size, 2)) for p in parts], axis=0)
    return low, high


def stacking_region(world: World, below: str, inset: float = 0.0) -> Region:
    """The top of block ``below``, to stack another block on."""
    return Region.top_of(world, below, inset=inset)
