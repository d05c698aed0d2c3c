"""A simulated scene: one PyBullet client of its own, named bodies, robots, held objects.

Every call passes the world's ``physicsClientId``; nothing touches PyBullet's implicit
default client, so several worlds live side by side in one process (a benchmark worker, a
stream testing a hypothesis in a copy) and never see each other's bodies. Bodies are added by
name and looked up by name; a wrong name is a :class:`~coast_z3.errors.SimError` that lists
the known ones. :meth:`World.snapshot` and :meth:`World.restore` save and put back every pose,
joint and attachment, so a stream can try a configuration and leave the world as it was.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from ..errors import SimError
from .geometry import Pose, Vec3, invert, multiply
from .robot import Robot

RGBA = tuple[float, float, float, float]
COLOURS: dict[str, RGBA] = {
    "red": (0.84, 0.15, 0.16, 1.0), "blue": (0.12, 0.47, 0.71, 1.0),
    "green": (0.17, 0.63, 0.17, 1.0), "yellow": (0.95, 0.8, 0.1, 1.0),
    "purple": (0.58, 0.4, 0.74, 1.0), "orange": (1.0, 0.5, 0.05, 1.0),
    "grey": (0.6, 0.6, 0.6, 1.0), "brown": (0.55, 0.4, 0.3, 1.0),
    "wood": (0.76, 0.6, 0.42, 1.0), "white": (0.95, 0.95, 0.95, 1.0),
    "cyan": (0.09, 0.75, 0.81, 1.0), "pink": (0.89, 0.47, 0.76, 1.0)}


@dataclass(frozen=True, slots=True)
class Part:
    """A box of a body: full ``size`` (metres) at ``offset`` in the body frame; with
    ``cylinder``, an upright cylinder of diameter ``size[0]`` and height ``size[2]``."""

    size: Vec3
    offset: Vec3 = (0.0, 0.0, 0.0)
    cylinder: bool = False


@dataclass(frozen=True, slots=True)
class BodyInfo:
    name: str
    id: int
    category: str  # block, table, shelf, container, lid, pot, plate, ...
    fixed: bool
    parts: tuple[Part, ...]
    colour: str

    @property
    def size(self) -> Vec3:
        """The extents of a single-box body (the box's full size)."""
        return self.parts[0].size


@dataclass(frozen=True, slots=True)
class Attachment:
    """``body`` held by ``robot``: its pose in the robot's tool frame."""

    body: str
    robot: str
    grasp: Pose


@dataclass(frozen=True, slots=True)
class WorldState:
    poses: tuple[tuple[str, Pose], ...]
    configurations: tuple[tuple[str, tuple[float, ...], float], ...]
    attachments: tuple[Attachment, ...]


@dataclass(frozen=True, slots=True)
class Camera:
    """A look-at camera: ``target`` seen from ``distance`` at ``yaw``/``pitch`` degrees."""

    target: Vec3 = (0.5, 0.0, 0.3)
    distance: float = 1.8
    yaw: float = 50.0
    pitch: float = -35.0
    width: int = 640
    height: int = 480
    fov: float = 60.0


class World:
    def __init__(self, gravity: float = -9.81) -> None:
        self.client = pb.connect(pb.DIRECT)
        pb.setGravity(0, 0, gravity, physicsClientId=self.client)
        self.bodies: dict[str, BodyInfo] = {}
        self.robots: dict[str, Robot] = {}
        self.attachments: dict[str, Attachment] = {}
        self.markers: dict[str, int] = {}  # visual-only bodies (tile outlines): no collisions
        self._closed = False

    # ------------------------------------------------------------------ life cycle
    def close(self) -> None:
        if not self._closed:
            pb.disconnect(physicsClientId=self.client)
            self._closed = True

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # a forgotten world must not keep its server alive
        with contextlib.suppress(Exception):  # at interpreter shutdown pybullet may be gone
            self.close()

    # ------------------------------------------------------------------ building
    def _new_name(self, name: str) -> str:
        if name in self.bodies or name in self.robots:
            raise SimError(f"the world already has a body named {name!r}")
        return name

    def add_box(self, name: str, size: Vec3, position: Vec3,
                orientation=(0.0, 0.0, 0.0, 1.0), *, colour: str = "blue",
                category: str = "block", fixed: bool = False, mass: float = 0.2) -> BodyInfo:
        """A box of full extents ``size`` centred at ``position``."""
        return self.add_compound(name, [Part((size[0], size[1], size[2]))], position, orientation,
                                 colour=colour, category=category, fixed=fixed, mass=mass)

    def add_compound(self, name: str, parts: Sequence[Part], position: Vec3,
                     orientation=(0.0, 0.0, 0.0, 1.0), *, colour: str = "wood",
                     category: str = "fixture", fixed: bool = True, mass: float = 0.0
                     ) -> BodyInfo:
        """One body made of boxes (a shelf, a container): a single PyBullet body, so the
        collision checker tests it in one query once its parts' bounds overlap."""
        self._new_name(name)
        if colour not in COLOURS:
            raise SimError(f"unknown colour {colour!r}; known: {', '.join(sorted(COLOURS))}")
        if not parts:
            raise SimError(f"body {name!r} needs at least one part")
        for part in parts:
            if part.cylinder and abs(part.size[0] - part.size[1]) > 1e-9:
                raise SimError(f"body {name!r}: a cylinder part has size (d, d, h), "
                               f"got {part.size}")
        kinds = [pb.GEOM_CYLINDER if part.cylinder else pb.GEOM_BOX for part in parts]
        halves = [[s / 2 for s in part.size] for part in parts]
        radii = [part.size[0] / 2 for part in parts]
        lengths = [part.size[2] for part in parts]
        offsets = [list(part.offset) for part in parts]
        collision = pb.createCollisionShapeArray(
            kinds, radii=radii, halfExtents=halves, lengths=lengths,
            collisionFramePositions=offsets, physicsClientId=self.client)
        visual = pb.createVisualShapeArray(
            kinds, radii=radii, halfExtents=halves, lengths=lengths,
            visualFramePositions=offsets, rgbaColors=[list(COLOURS[colour])] * len(parts),
            physicsClientId=self.client)
        body = pb.createMultiBody(0.0 if fixed else mass, collision, visual, position,
                                  orientation, physicsClientId=self.client)
        info = BodyInfo(name, body, category, fixed, tuple(parts), colour)
        self.bodies[name] = info
        return info

    def add_marker(self, name: str, size: Vec3, position: Vec3, colour: str) -> int:
        """A box that is only drawn (a tile on a shelf floor): it has no collision shape and
        is not one of :attr:`bodies`, so no collision test, sampler or description sees it."""
        if name in self.markers:
            raise SimError(f"the world already has a marker named {name!r}")
        if colour not in COLOURS:
            raise SimError(f"unknown colour {colour!r}; known: {', '.join(sorted(COLOURS))}")
        visual = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[s / 2 for s in size],
                                      rgbaColor=list(COLOURS[colour]),
                                      physicsClientId=self.client)
        self.markers[name] = pb.createMultiBody(0.0, -1, visual, position,
                                                physicsClientId=self.client)
        return self.markers[name]

    def set_part_visible(self, name: str, part: int, visible: bool) -> None:
        """Draw part ``part`` of body ``name`` or leave it out of images (a shelf's roof,
        which hides what stands under it from a camera above); collisions are unchanged."""
        info = self.body(name)
        if not 0 <= part < len(info.parts):
            raise SimError(f"{name!r} has parts 0 to {len(info.parts) - 1}, not {part}")
        rgba = list(COLOURS[info.colour][:3]) + [1.0 if visible else 0.0]
        pb.changeVisualShape(info.id, -1, shapeIndex=part, rgbaColor=rgba,
                             physicsClientId=self.client)

    def add_robot(self, name: str, base: Pose | None = None) -> Robot:
        """A Panda with its base at ``base`` (default the origin)."""
        base = base or Pose((0.0, 0.0, 0.0))
        self._new_name(name)
        robot = Robot(self, name, base)
        self.robots[name] = robot
        return robot

    # ------------------------------------------------------------------ lookup
    def body(self, name: str) -> BodyInfo:
        try:
            return self.bodies[name]
        except KeyError:
            raise SimError(f"no body named {name!r}; the world has: "
                           f"{', '.join(sorted(self.bodies)) or 'none'}") from None

    def robot(self, name: str) -> Robot:
        try:
            return self.robots[name]
        except KeyError:
            raise SimError(f"no robot named {name!r}; the world has: "
                           f"{', '.join(sorted(self.robots)) or 'none'}") from None

    def movable(self) -> list[str]:
        return sorted(n for n, b in self.bodies.items() if not b.fixed)

    def fixed(self) -> list[str]:
        return sorted(n for n, b in self.bodies.items() if b.fixed)

    # ------------------------------------------------------------------ poses
    def pose(self, name: str) -> Pose:
        position, orientation = pb.getBasePositionAndOrientation(self.body(name).id,
                                                                 physicsClientId=self.client)
        return Pose(tuple(position), tuple(orientation))

    def set_pose(self, name: str, pose: Pose) -> None:
        pb.resetBasePositionAndOrientation(self.body(name).id, pose.position,
                                           pose.orientation, physicsClientId=self.client)
        pb.resetBaseVelocity(self.body(name).id, [0, 0, 0], [0, 0, 0],
                             physicsClientId=self.client)

    def aabb(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        low, high = pb.getAABB(self.body(name).id, physicsClientId=self.client)
        return np.array(low), np.array(high)

    def part_aabbs(self, name: str) -> list[tuple[np.ndarray, np.ndarray]]:
        """World bounds of each part of a body (exact for axis-aligned bodies, conservative
        otherwise): the collision checker's cheap first test."""
        info = self.body(name)
        pose = self.pose(name)
        rotation = pose.matrix()[:3, :3]
        out = []
        for part in info.parts:
            centre = rotation @ np.array(part.offset) + np.array(pose.position)
            half = np.abs(rotation) @ (np.array(part.size) / 2)
            out.append((centre - half, centre + half))
        return out

    # ------------------------------------------------------------------ holding
    def attach(self, body: str, robot: str) -> Attachment:
        """``robot`` holds ``body`` as they are now (the grasp is their relative pose)."""
        holder = self.robot(robot)
        grasp = multiply(invert(holder.tool_pose()), self.pose(body))
        attachment = Attachment(self.body(body).name, robot, grasp)
        self.attachments[body] = attachment
        return attachment

    def detach(self, body: str) -> None:
        if self.attachments.pop(body, None) is None:
            raise SimError(f"{body!r} is not held")

    def held_by(self, robot: str) -> list[Attachment]:
        return [a for a in self.attachments.values() if a.robot == robot]

    def carry(self, robot: str, q=None) -> None:
        """Move what ``robot`` holds to where its grasp puts it at configuration ``q``."""
        holder = self.robot(robot)
        tool = holder.tool_pose(q)
        for attachment in self.held_by(robot):
            self.set_pose(attachment.body, multiply(tool, attachment.grasp))

    # ------------------------------------------------------------------ state
    def snapshot(self) -> WorldState:
        poses = tuple((name, self.pose(name)) for name in sorted(self.bodies))
        configurations = tuple((name, tuple(float(v) for v in r.configuration()), r.gripper())
                               for name, r in sorted(self.robots.items()))
        return WorldState(poses, configurations, tuple(self.attachments.values()))

    def restore(self, state: WorldState) -> None:
        for name, pose in state.poses:
            self.set_pose(name, pose)
        for name, q, gripper in state.configurations:
            self.robots[name].set_configuration(q)
            self.robots[name].set_gripper(gripper)
        self.attachments = {a.body: a for a in state.attachments}

    @contextmanager
    def preserved(self) -> Iterator[World]:
        """``with world.preserved():`` anything done inside is undone on the way out."""
        state = self.snapshot()
        try:
            yield self
        finally:
            self.restore(state)

    # ------------------------------------------------------------------ seeing
    def _matrices(self, camera: Camera) -> tuple[list[float], list[float]]:
        view = pb.computeViewMatrixFromYawPitchRoll(camera.target, camera.distance, camera.yaw,
                                                    camera.pitch, 0.0, 2,
                                                    physicsClientId=self.client)
        projection = pb.computeProjectionMatrixFOV(camera.fov, camera.width / camera.height,
                                                   0.05, 10.0, physicsClientId=self.client)
        return list(view), list(projection)

    def project(self, camera: Camera, point: Vec3) -> tuple[float, float]:
        """The pixel (column, row) where ``camera`` draws world point ``point``: for labels
        drawn over a rendered image."""
        view, projection = self._matrices(camera)
        # PyBullet's matrices are column-major OpenGL ones
        clip = (np.array(projection).reshape(4, 4).T @ np.array(view).reshape(4, 4).T
                @ np.array([*point, 1.0]))
        x, y = clip[0] / clip[3], clip[1] / clip[3]
        return (float((x + 1) / 2 * camera.width), float((1 - y) / 2 * camera.height))

    def render(self, camera: Camera = Camera()) -> np.ndarray:
        """An RGB image (height, width, 3) of uint8, rendered headless by TinyRenderer."""
        view, projection = self._matrices(camera)
        _, _, rgba, _, _ = pb.getCameraImage(camera.width, camera.height, view, projection,
                                             renderer=pb.ER_TINY_RENDERER,
                                             physicsClientId=self.client)
        image = np.reshape(np.asarray(rgba, dtype=np.uint8), (camera.height, camera.width, 4))
        return image[:, :, :3].copy()

    def render_png(self, camera: Camera = Camera()) -> bytes:
        from PIL import Image

        buffer = io.BytesIO()
        Image.fromarray(self.render(camera)).save(buffer, format="PNG")
        return buffer.getvalue()

    def describe(self) -> str:
        """The text geometry a VLM reads: every body with its type, position, orientation
        (yaw), size and what supports it, sorted by name, numbers to the millimetre."""
        lines = ["Scene (metres, world frame, z up):"]
        for name, robot in sorted(self.robots.items()):
            x, y, z = robot.base.position
            lines.append(f"  robot {name}: Franka Panda, base at ({x:.3f}, {y:.3f}, {z:.3f})")
        for name in sorted(self.bodies):
            info = self.bodies[name]
            pose = self.pose(name)
            low, high = self.bounds(name)
            x, y, z = pose.position
            size = " x ".join(f"{s:.3f}" for s in (high - low))
            kind = "fixed" if info.fixed else "movable"
            support = self.support(name)
            held = self.attachments.get(name)
            where = (f", held by {held.robot}" if held else
                     f", on {support}" if support else "")
            lines.append(f"  {name}: {info.colour} {info.category} ({kind}), centre "
                         f"({x:.3f}, {y:.3f}, {z:.3f}), yaw {np.degrees(_yaw(pose)):.0f} deg, "
                         f"size {size}{where}")
        return "\n".join(lines)

    def bounds(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """The world bounds of a body from its geometry (PyBullet's AABB adds a margin)."""
        boxes = self.part_aabbs(name)
        return (np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0))

    def support(self, name: str, tolerance: float = 0.01) -> str | None:
        """The body ``name`` rests on: the one with a top surface just below its bottom and
        under its footprint, the closest such (None when it rests on nothing)."""
        low, high = self.bounds(name)
        best: tuple[float, str] | None = None
        for other in self.bodies:
            if other == name:
                continue
            for part_low, part_high in self.part_aabbs(other):
                top = part_high[2]
                # under the footprint: a lid rests on a pot's rim, not on its centre
                inside = (part_low[0] < high[0] - 1e-6 and low[0] + 1e-6 < part_high[0]
                          and part_low[1] < high[1] - 1e-6 and low[1] + 1e-6 < part_high[1])
                gap = low[2] - top
                if inside and -tolerance <= gap <= tolerance + 0.005 and (
                        best is None or abs(gap) < best[0]):
                    best = (abs(gap), other)
        return best[1] if best else None


def _yaw(pose: Pose) -> float:
    x, y, z, w = pose.orientation
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
