"""Execution check: replay trajectories in the simulation with physics stepping.

Planning moves bodies by resetting poses; execution is the real test. The arm follows each
trajectory under position control, densely interpolated; a grasp is a fixed constraint from
the tool link to the body at their relative pose when the grasp closes (the fingers stay as
they are, so they do not fight the constraint); a release removes it and lets the body
settle under gravity. At the end :meth:`Executor.check` compares where bodies are with where
the plan says they should be.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pybullet as pb

from ..errors import SimError
from .geometry import Pose, invert, multiply
from .streams import Trajectory
from .world import World


@dataclass
class ExecutionReport:
    ok: bool
    reason: str
    errors: dict[str, float] = field(default_factory=dict)  # body -> position error (m)


class Executor:
    def __init__(self, world: World, *, joint_step: float = 0.01, steps_per_point: int = 2,
                 force: float = 500.0, observer: Callable[[], None] | None = None,
                 observe_every: int = 0) -> None:
        """``observer`` is called every ``observe_every`` physics steps (a GIF recorder
        renders a frame there)."""
        self.world = world
        self.observer = observer
        self.observe_every = observe_every
        self.joint_step = joint_step
        self.steps_per_point = steps_per_point
        self.force = force
        self.constraints: dict[str, int] = {}
        self.steps = 0

    def _step(self, count: int) -> None:
        for _ in range(count):
            pb.stepSimulation(physicsClientId=self.world.client)
            self.steps += 1
            if self.observer is not None and self.observe_every and \
                    self.steps % self.observe_every == 0:
                self.observer()

    def follow(self, trajectory: Trajectory) -> None:
        robot = self.world.robot(trajectory.robot)
        indices = [j.index for j in robot.arm]
        path = trajectory.array()
        for a, b in zip(path[:-1], path[1:]):
            count = max(1, int(np.ceil(np.max(np.abs(b - a)) / self.joint_step)))
            for t in np.linspace(0.0, 1.0, count + 1)[1:]:
                q = a + t * (b - a)
                pb.setJointMotorControlArray(robot.id, indices, pb.POSITION_CONTROL,
                                             targetPositions=list(q),
                                             forces=[self.force] * len(indices),
                                             physicsClientId=self.world.client)
                self._step(self.steps_per_point)
        self._step(20)  # let the arm arrive

    def hold(self, robot_name: str) -> None:
        """Keep ``robot_name``'s arm where it is under position control (an arm that waits
        while another moves; left to PyBullet's default motors it sags under gravity)."""
        robot = self.world.robot(robot_name)
        pb.setJointMotorControlArray(robot.id, [j.index for j in robot.arm], pb.POSITION_CONTROL,
                                     targetPositions=[float(v) for v in robot.configuration()],
                                     forces=[self.force] * len(robot.arm),
                                     physicsClientId=self.world.client)

    def grasp(self, robot_name: str, body: str) -> None:
        robot = self.world.robot(robot_name)
        link = pb.getLinkState(robot.id, robot.tool_link, computeForwardKinematics=True,
                               physicsClientId=self.world.client)
        tool = Pose(tuple(link[0]), tuple(link[1]))  # the COM frame: constraints use it
        relative = multiply(invert(tool), self.world.pose(body))
        child = invert(relative)  # the tool frame seen from the body
        self.constraints[body] = pb.createConstraint(
            robot.id, robot.tool_link, self.world.body(body).id, -1, pb.JOINT_FIXED,
            jointAxis=[0, 0, 0], parentFramePosition=[0, 0, 0],
            childFramePosition=list(child.position),
            childFrameOrientation=list(child.orientation),
            physicsClientId=self.world.client)
        pb.changeConstraint(self.constraints[body], maxForce=1000,
                            physicsClientId=self.world.client)

    def release(self, body: str, settle: int = 120) -> None:
        constraint = self.constraints.pop(body, None)
        if constraint is None:
            raise SimError(f"{body!r} is not grasped")
        pb.removeConstraint(constraint, physicsClientId=self.world.client)
        self._step(settle)

    def settle(self, steps: int = 240) -> None:
        self._step(steps)

    def check(self, expected: dict[str, Pose], tolerance: float = 0.02) -> ExecutionReport:
        """Every body in ``expected`` within ``tolerance`` metres of its planned position."""
        errors = {name: float(np.linalg.norm(np.subtract(self.world.pose(name).position,
                                                         pose.position)))
                  for name, pose in expected.items()}
        off = {n: e for n, e in errors.items() if e > tolerance}
        if off:
            worst = max(off, key=off.__getitem__)
            return ExecutionReport(False, f"{len(off)} body(ies) not where planned; {worst} is "
                                          f"{off[worst]:.3f} m off", errors)
        return ExecutionReport(True, "every body where planned", errors)
