"""A robot arm in a :class:`~coast_z3.sim.world.World`: the Franka Panda of ``pybullet_data``.

Joints are named records (:class:`JointInfo`), never indices into ``getJointInfo`` tuples.
The arm's kinematics come from its URDF (:mod:`.kinematics`), so FK and IK run in batches in
numpy; PyBullet holds the collision geometry and the state.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pybullet as pb
import pybullet_data

from .geometry import Pose, matrix_pose
from .ik import IKOptions, ik_solutions
from .kinematics import load_chain

if TYPE_CHECKING:
    from .world import World

PANDA_URDF = str(Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf")
#: A comfortable ready pose: elbow up, hand pointing down in front of the base.
PANDA_READY = (0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.785)
FINGER_OPEN = 0.04
DEFAULT_IK = IKOptions(iterations=100)


@dataclass(frozen=True, slots=True)
class JointInfo:
    index: int
    name: str
    kind: int  # pybullet.JOINT_REVOLUTE, JOINT_PRISMATIC, JOINT_FIXED
    lower: float
    upper: float
    max_velocity: float
    link_name: str
    parent_index: int


def _joint_info(body: int, index: int, client: int) -> JointInfo:
    raw = pb.getJointInfo(body, index, physicsClientId=client)
    return JointInfo(index=raw[0], name=raw[1].decode(), kind=raw[2], lower=raw[8],
                     upper=raw[9], max_velocity=raw[11], link_name=raw[12].decode(),
                     parent_index=raw[16])


class Robot:
    """A Panda with its base at ``base`` (a :class:`Pose`)."""

    arm_joint_names = tuple(f"panda_joint{i}" for i in range(1, 8))
    finger_joint_names = ("panda_finger_joint1", "panda_finger_joint2")
    hand_link_names = ("panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_grasptarget")

    def __init__(self, world: World, name: str, base: Pose, urdf: str = PANDA_URDF) -> None:
        self.world = world
        self.name = name
        self.base = base
        self.urdf = urdf
        client = world.client
        self.id = pb.loadURDF(urdf, base.position, base.orientation, useFixedBase=True,
                              physicsClientId=client)
        count = pb.getNumJoints(self.id, physicsClientId=client)
        self.joints = tuple(_joint_info(self.id, i, client) for i in range(count))
        by_name = {j.name: j for j in self.joints}
        self.arm = tuple(by_name[n] for n in self.arm_joint_names)
        self.fingers = tuple(by_name[n] for n in self.finger_joint_names)
        links = {j.link_name: j.index for j in self.joints}
        self.tool_link = links["panda_grasptarget"]
        self.hand_links = frozenset(links[n] for n in self.hand_link_names)
        self.links = (-1,) + tuple(j.index for j in self.joints)
        self.moving_links = tuple(j.index for j in self.joints)
        self.chain = load_chain(urdf, "panda_link0", "panda_link7", "panda_grasptarget")
        self.lower = np.array([j.lower for j in self.arm])
        self.upper = np.array([j.upper for j in self.arm])
        self.base_matrix = base.matrix()
        self._arm_indices = [j.index for j in self.arm]
        self._self_pairs: tuple[tuple[int, int], ...] | None = None
        self.set_configuration(PANDA_READY)
        self.set_gripper(FINGER_OPEN)

    # ------------------------------------------------------------------ state
    def configuration(self) -> np.ndarray:
        states = pb.getJointStates(self.id, self._arm_indices, physicsClientId=self.world.client)
        return np.array([s[0] for s in states])

    def set_configuration(self, q) -> None:
        pb.resetJointStatesMultiDof(self.id, self._arm_indices, [[float(v)] for v in q],
                                    physicsClientId=self.world.client)

    def gripper(self) -> float:
        return float(pb.getJointState(self.id, self.fingers[0].index,
                                      physicsClientId=self.world.client)[0])

    def set_gripper(self, width: float) -> None:
        """Each finger at ``width`` (0 closed, 0.04 open)."""
        width = float(np.clip(width, 0.0, FINGER_OPEN))
        for finger in self.fingers:
            pb.resetJointState(self.id, finger.index, width, physicsClientId=self.world.client)

    def open_gripper(self) -> None:
        self.set_gripper(FINGER_OPEN)

    def close_gripper(self, width: float = 0.0) -> None:
        """Close to ``width`` per finger (e.g. half an object's width to hold it)."""
        self.set_gripper(width)

    # ------------------------------------------------------------------ kinematics
    def tool_matrix(self, q=None) -> np.ndarray:
        q = self.configuration() if q is None else np.asarray(q, dtype=float)
        return self.chain.forward(q[None, :], self.base_matrix)[0]

    def tool_pose(self, q=None) -> Pose:
        return matrix_pose(self.tool_matrix(q))

    def ik(self, target: Pose | np.ndarray, rng: np.random.Generator, *,
           reference=None, options: IKOptions = DEFAULT_IK) -> np.ndarray:
        """IK solutions for the tool at ``target``, nearest to ``reference`` (default the
        current configuration) first; not yet checked for collision."""
        matrix = target.matrix() if isinstance(target, Pose) else np.asarray(target)
        reference = self.configuration() if reference is None else np.asarray(reference)
        return ik_solutions(self.chain, matrix, rng, base=self.base_matrix,
                            reference=reference, seeds=reference, options=options)

    def ik_free(self, target: Pose | np.ndarray, check, rng: np.random.Generator, *,
                reference=None, attempts: int = 3, options: IKOptions = DEFAULT_IK
                ) -> np.ndarray | None:
        """The first IK solution that ``check`` accepts (collision-free), nearest to
        ``reference`` first, trying ``attempts`` batches of seeds; None if there is none."""
        for _ in range(attempts):
            for q in self.ik(target, rng, reference=reference, options=options):
                if check(q):
                    return q
        return None

    def within_limits(self, q) -> bool:
        q = np.asarray(q)
        return bool(np.all(q >= self.lower - 1e-9) and np.all(q <= self.upper + 1e-9))

    # ------------------------------------------------------------------ self-collision pairs
    def self_collision_pairs(self) -> tuple[tuple[int, int], ...]:
        """Link pairs that can come into contact: not parent and child, not touching in
        every configuration (the hand and link 7, the two fingers), and within 5 cm of each
        other in some of 1000 seeded random configurations (a wide net: pairs that can
        never meet, such as link 0 and link 2, are dropped). Computed once per robot."""
        if self._self_pairs is None:
            client = self.world.client
            parent = {j.index: j.parent_index for j in self.joints}
            candidates = [(a, b) for a in self.links for b in self.links
                          if a < b and parent.get(b) != a and parent.get(a) != b]
            saved = self.configuration()
            rng = np.random.default_rng(0)
            near = dict.fromkeys(candidates, 0)
            touching = dict.fromkeys(candidates, 0)
            samples = rng.uniform(self.lower, self.upper, size=(1000, len(self.lower)))
            for q in samples:
                self.set_configuration(q)
                for a, b in candidates:
                    points = pb.getClosestPoints(self.id, self.id, 0.05, a, b,
                                                 physicsClientId=client)
                    if points:
                        near[(a, b)] += 1
                        if min(pt[8] for pt in points) <= 0.0:
                            touching[(a, b)] += 1
            self.set_configuration(saved)
            self._self_pairs = tuple(pair for pair in candidates
                                     if near[pair] and touching[pair] < len(samples))
        return self._self_pairs
