"""Batched forward kinematics and Jacobians of a serial arm, in numpy, from its URDF.

The chain (joint origins, axes, limits, from the base link to the tool link) is read from the
URDF itself, so it is exact for the model PyBullet loads; PyBullet's ``getJointInfo`` gives
joint frames relative to the parent's inertial frame, which would be a trap here. Everything
is vectorised over a batch of configurations, which is what makes many-seed IK cheap.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .geometry import rpy_matrix


@dataclass(frozen=True)
class ChainJoint:
    name: str
    kind: str  # revolute, prismatic, fixed
    origin: np.ndarray  # 4x4, parent link frame -> joint frame
    axis: np.ndarray  # in the joint frame
    lower: float
    upper: float


@dataclass(frozen=True)
class Chain:
    """The joints from ``base`` to ``tip``; ``tool`` is a fixed offset after the tip."""

    base: str
    tip: str
    joints: tuple[ChainJoint, ...]
    tool: np.ndarray  # 4x4 offset of the tool frame from the tip link

    @property
    def movable(self) -> tuple[ChainJoint, ...]:
        return tuple(j for j in self.joints if j.kind != "fixed")

    @property
    def lower(self) -> np.ndarray:
        return np.array([j.lower for j in self.movable])

    @property
    def upper(self) -> np.ndarray:
        return np.array([j.upper for j in self.movable])

    def forward(self, q: np.ndarray, base: np.ndarray | None = None,
                frames: bool = False):
        """Tool transforms (N, 4, 4) for configurations ``q`` (N, dof), in the frame
        ``base`` (4x4, default the chain's base). With ``frames``, also each movable
        joint's origin (N, dof, 3) and world axis (N, dof, 3) for the Jacobian."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        n = q.shape[0]
        current = np.broadcast_to(np.eye(4) if base is None else base, (n, 4, 4)).copy()
        origins, axes = [], []
        column = 0
        for joint in self.joints:
            current = current @ joint.origin
            if joint.kind == "fixed":
                continue
            axis_world = current[:, :3, :3] @ joint.axis
            origins.append(current[:, :3, 3].copy())
            axes.append(axis_world)
            angle = q[:, column]
            column += 1
            if joint.kind == "revolute":
                current = current @ _axis_rotation(joint.axis, angle)
            else:
                step = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
                step[:, :3, 3] = joint.axis * angle[:, None]
                current = current @ step
        tool = current @ self.tool
        if not frames:
            return tool
        return tool, np.stack(origins, axis=1), np.stack(axes, axis=1)

    def jacobian(self, q: np.ndarray, base: np.ndarray | None = None):
        """Tool transforms (N, 4, 4) and geometric Jacobians (N, 6, dof): linear rows first."""
        tool, origins, axes = self.forward(q, base, frames=True)
        position = tool[:, None, :3, 3]
        linear = np.cross(axes, position - origins)
        return tool, np.concatenate([np.swapaxes(linear, 1, 2), np.swapaxes(axes, 1, 2)],
                                    axis=1)


def _axis_rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Batched 4x4 rotations about a unit ``axis`` by ``angle`` (N,) (Rodrigues)."""
    n = angle.shape[0]
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    t = 1 - c
    m = np.zeros((n, 4, 4))
    m[:, 0, 0] = t * x * x + c
    m[:, 0, 1] = t * x * y - s * z
    m[:, 0, 2] = t * x * z + s * y
    m[:, 1, 0] = t * x * y + s * z
    m[:, 1, 1] = t * y * y + c
    m[:, 1, 2] = t * y * z - s * x
    m[:, 2, 0] = t * x * z - s * y
    m[:, 2, 1] = t * y * z + s * x
    m[:, 2, 2] = t * z * z + c
    m[:, 3, 3] = 1.0
    return m


def _origin(element) -> np.ndarray:
    m = np.eye(4)
    if element is None:
        return m
    xyz = [float(v) for v in element.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in element.get("rpy", "0 0 0").split()]
    m[:3, :3] = rpy_matrix(*rpy)
    m[:3, 3] = xyz
    return m


def _link_of(joint: ET.Element, tag: str, urdf: str | Path) -> str:
    """The link named by a joint's ``<parent>`` or ``<child>`` element."""
    element = joint.find(tag)
    link = None if element is None else element.get("link")
    if link is None:
        raise ValueError(f"{urdf}: joint {joint.get('name')!r} has no <{tag} link=...>")
    return link


def load_chain(urdf: str | Path, base: str, tip: str, tool: str | None = None) -> Chain:
    """The serial chain ``base`` -> ``tip`` of ``urdf``; ``tool``, a link fixed to the tip
    (or below it through fixed joints), gives the tool offset."""
    root = ET.parse(str(urdf)).getroot()
    by_child = {}
    for joint in root.iter("joint"):
        by_child[_link_of(joint, "child", urdf)] = joint

    def path(start: str, end: str) -> list:
        joints = []
        link = end
        while link != start:
            joint = by_child.get(link)
            if joint is None:
                raise ValueError(f"{urdf}: no chain from {start!r} to {end!r}")
            joints.append(joint)
            link = _link_of(joint, "parent", urdf)
        return joints[::-1]

    def convert(joint) -> ChainJoint:
        kind = joint.get("type")
        kind = "revolute" if kind in ("revolute", "continuous") else kind
        axis_el = joint.find("axis")
        axis = np.array([float(v) for v in (axis_el.get("xyz") if axis_el is not None
                                            else "1 0 0").split()])
        limit = joint.find("limit")
        lower = float(limit.get("lower", -np.pi)) if limit is not None else -np.pi
        upper = float(limit.get("upper", np.pi)) if limit is not None else np.pi
        return ChainJoint(joint.get("name"), kind, _origin(joint.find("origin")),
                          axis / np.linalg.norm(axis), lower, upper)

    joints = tuple(convert(j) for j in path(base, tip))
    offset = np.eye(4)
    if tool is not None and tool != tip:
        for joint in path(tip, tool):
            if joint.get("type") != "fixed":
                raise ValueError(f"{urdf}: the tool {tool!r} must be fixed to {tip!r}")
            offset = offset @ _origin(joint.find("origin"))
    return Chain(base, tip, joints, offset)
