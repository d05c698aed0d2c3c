"""Execution check: replay trajectories in the simulation with physics stepping.

Planning moves bodies by resetting poses; execution is the real test. The arm follows each
trajectory under position control, densely interpolated; a grasp is a fixed constraint from
the tool link to the body at their relative pose when the grasp closes (the fingers stay as
they are, so they do not fight the constraint); a release removes it and lets the body
settle under gravity. At the end :meth:`Executor.check` compares where bodies are with where
the plan says they should be.

:func:`replay` is the loop every pick-and-place domain runs a plan with: each action is an
:class:`ArmMotion` (from home to the pre-grasp, the approach in, grasp or let go, the approach
back out, home again), optionally recorded as a GIF; the domain maps its actions' arguments to
those motions and judges the end state with its own goal check.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pybullet as pb

from ..errors import SimError
from .geometry import Pose, invert, multiply
from .images import render_image, write_gif
from .streams import Trajectory
from .world import Camera, World

FRAME_EVERY = 150  # physics steps between GIF frames (240 steps are one simulated second)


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


@dataclass(frozen=True, slots=True)
class ArmMotion:
    """One pick or place as :func:`replay` runs it: ``arm`` goes from home to the pre-grasp
    (``to``), along ``approach`` to the grasp, grasps ``body`` (``pick``) or lets it go at
    ``pose``, goes back along the approach and home again (``back`` is stored from home to
    the pre-grasp, as the motion planner found it: it runs reversed)."""

    pick: bool
    arm: str
    body: str
    pose: Pose
    to: Trajectory
    approach: Trajectory
    back: Trajectory


@dataclass(frozen=True, slots=True)
class Execution:
    """What a physics replay of a plan reports: did it do what it says (``ok``), why not
    (``reason``), and how many GIF frames it recorded."""

    ok: bool
    reason: str
    frames: int = 0


def replay(world: World, motions: Iterable[ArmMotion], expected: Mapping[str, Pose], *,
           camera: Camera, gif: str | None = None, hold: Sequence[str] = (),
           released: Callable[[ArmMotion], None] | None = None,
           judge: Callable[[ExecutionReport], ExecutionReport] | None = None) -> Execution:
    """Run ``motions`` in ``world`` with physics, then let it settle and check that every
    body of ``expected`` is where the plan put it (a picked body leaves ``expected``, a
    placed one enters it at its pose) and, if that holds, ``judge`` the end state (the
    domain's goal: the report it returns is the verdict). ``hold`` names arms kept where they
    are under position control while another moves (at the start and after each of their
    motions); ``released(motion)`` is called right after each release, for what a domain
    reads off the physics then. With ``gif`` a frame is taken at the start, every
    :data:`FRAME_EVERY` physics steps and at the end, and written there. The caller closes
    the world."""
    frames: list = []

    def record() -> None:
        frames.append(render_image(world, camera))

    executor = Executor(world, observer=record if gif else None,
                        observe_every=FRAME_EVERY if gif else 0)
    for arm in hold:
        executor.hold(arm)
    if gif:
        record()
    where = dict(expected)
    for motion in motions:
        executor.follow(motion.to)
        executor.follow(motion.approach)
        if motion.pick:
            executor.grasp(motion.arm, motion.body)
            where.pop(motion.body, None)
        else:
            executor.release(motion.body)
            where[motion.body] = motion.pose
            if released is not None:
                released(motion)
        executor.follow(motion.approach.reverse())
        executor.follow(motion.back.reverse())
        if motion.arm in hold:
            executor.hold(motion.arm)
    executor.settle()
    if gif:
        record()
    report = executor.check(where)
    if report.ok and judge is not None:
        report = judge(report)
    if gif:
        write_gif(frames, gif)
    return Execution(report.ok, report.reason, len(frames))
