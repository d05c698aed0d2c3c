"""Motion streams over one world, as PDDLStream generator functions.

:class:`MotionStreams` offers what a pick-and-place domain's stream.pddl declares:
``sample_grasp``, ``sample_placement``, ``inverse_kinematics`` (with the straight-line
approach from the pre-grasp), ``plan_free_motion``, ``plan_holding_motion`` and the
collision tests. The generators yield output tuples (``None`` for "nothing this time"), which
is what ``from_gen_fn`` wraps; tests return booleans (``from_test``). Fluent streams take
``fluents=[("atpose", body, pose), ...]`` (the planner's state) and plan with the bodies
where that state puts them. Every stream works inside ``world.preserved()``: it leaves the world as
it found it. Randomness comes from the ``rng`` given at construction.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import pybullet as pb

from ..errors import SimError
from .collision import CollisionChecker
from .geometry import Pose, Vec3, invert, multiply
from .ik import IKOptions
from .motion import cartesian_path, rrt_connect
from .samplers import Grasp, Region, box_grasps, sample_placements
from .world import World

SEEDED_IK = IKOptions(seeds=0, iterations=300)  # the ik_seed alone, given time to converge


@dataclass(frozen=True, slots=True)
class Conf:
    robot: str
    values: tuple[float, ...]

    def array(self) -> np.ndarray:
        return np.array(self.values)


@dataclass(frozen=True, slots=True)
class Trajectory:
    robot: str
    path: tuple[tuple[float, ...], ...]
    holding: str | None = None
    grasp: Grasp | None = None

    def array(self) -> np.ndarray:
        return np.array(self.path)

    def reverse(self) -> Trajectory:
        return Trajectory(self.robot, self.path[::-1], self.holding, self.grasp)

    @property
    def start(self) -> Conf:
        return Conf(self.robot, self.path[0])

    @property
    def end(self) -> Conf:
        return Conf(self.robot, self.path[-1])


def _conf(robot: str, q) -> Conf:
    return Conf(robot, tuple(round(float(v), 6) for v in q))


def _trajectory(robot: str, path, holding=None, grasp=None) -> Trajectory:
    return Trajectory(robot, tuple(tuple(round(float(v), 6) for v in q) for q in path),
                      holding, grasp)


@dataclass
class MotionStreams:
    world: World
    rng: np.random.Generator
    robot: str = "panda"
    regions: dict[str, Region] = field(default_factory=dict)
    allowed_approaches: Sequence[Vec3] | None = None
    pose_predicate: str = "atpose"
    #: a state's ``(atgrasp, arm, body, grasp)`` facts: what an arm (this one or another,
    #: at its current configuration) holds; the body is carried there, an obstacle of the
    #: motion like the arm holding it, instead of staying where the world last had it
    grasp_predicate: str = "atgrasp"
    yaws: Sequence[float] = (0.0, np.pi / 2)
    #: RRT-Connect's budget in tree extensions (about a second here): a count, so that a
    #: seed gives the same trajectories however loaded the machine; ``motion_time`` adds an
    #: optional wall-clock cap (seconds, None: none)
    motion_iterations: int = 400
    motion_time: float | None = None
    lift: float = 0.02  # metres above the support before moving sideways
    ik_attempts: int = 3
    margin: float = 0.005
    #: a configuration to start IK from before random seeds (a domain's home): batched IK
    #: stops when its first seed converges, usually a random one far from home, and a motion
    #: from home to there can take the whole RRT budget; from this seed alone, with more
    #: iterations, the solution stays in home's family (Shelf: within 1.5 rad of it)
    ik_seed: Sequence[float] | None = None

    # ------------------------------------------------------------------ fluents
    def apply(self, fluents: Iterable[Sequence]) -> None:
        """Put the bodies where the state's facts say (inside a ``world.preserved()``): a
        domain's own streams set up a state this way before their own checks."""
        self._apply(fluents)

    def _apply(self, fluents: Iterable[Sequence]) -> None:
        """Put the bodies where the state's pose facts say and what an arm holds in its hand
        (other facts are not geometry)."""
        for fact in fluents or ():
            name = str(fact[0]).lower()
            if name == self.pose_predicate:
                self.world.set_pose(fact[1], fact[2])
            elif name == self.grasp_predicate and len(fact) == 4 and fact[1] in \
                    self.world.robots:
                holder = self.world.robot(fact[1])
                self.world.set_pose(fact[2], _body_at(holder.tool_pose(), fact[3]))
                self.world.attach(fact[2], fact[1])

    def _checker(self, ignore: Sequence[str] = ()) -> CollisionChecker:
        return CollisionChecker(self.world, self.robot, margin=self.margin, ignore=ignore)

    # ------------------------------------------------------------------ samplers
    def sample_grasp(self, body: str) -> Iterator[tuple[Grasp] | None]:
        grasps = box_grasps(self.world, body, allowed=self.allowed_approaches)
        order = self.rng.permutation(len(grasps))
        for index in order:
            yield (grasps[int(index)],)

    def sample_placement(self, body: str, region: str, fluents=()) -> Iterator:
        if region not in self.regions:
            raise SimError(f"no placement region {region!r}; known: "
                           f"{', '.join(sorted(self.regions)) or 'none'}")
        while True:
            with self.world.preserved():
                self._apply(fluents)
                pose = next(sample_placements(self.world, body, self.regions[region],
                                              self.rng, yaws=self.yaws))
            yield None if pose is None else (pose,)

    # ------------------------------------------------------------------ kinematics
    def inverse_kinematics(self, body: str, pose: Pose, grasp: Grasp, fluents=()
                           ) -> Iterator[tuple[Conf, Trajectory] | None]:
        """The approach of a grasp at ``pose``: the configuration at the pre-grasp, ``lift``
        above, and the trajectory from there straight in to the lifted grasp and down onto
        it. Picking follows it in and back out (so the body leaves its support before it
        moves sideways); placing follows the same path with the body held. Checked with the
        hand alone (the body excepted: the fingers surround it) and, for the horizontal part,
        with the body carried."""
        robot = self.world.robot(self.robot)
        lift = Pose((0.0, 0.0, self.lift))
        while True:
            found = None
            with self.world.preserved():
                self._apply(fluents)
                self.world.set_pose(body, pose)
                hand = self._checker(ignore=[body])
                lifted = Pose(tuple(np.add(pose.position, lift.position)), pose.orientation)
                for attempt in range(self.ik_attempts):
                    if attempt == 0 and self.ik_seed is not None:
                        start = robot.ik_free(grasp.pregrasp_pose(lifted), hand, self.rng,
                                              reference=np.asarray(self.ik_seed), attempts=1,
                                              options=SEEDED_IK)
                    else:
                        start = robot.ik_free(grasp.pregrasp_pose(lifted), hand, self.rng,
                                              attempts=1)
                    if start is None:
                        continue
                    inward = cartesian_path(robot, start, grasp.tool_pose(lifted), hand,
                                            self.rng)
                    if inward.path is None:  # not ok
                        continue
                    down = cartesian_path(robot, inward.path[-1], grasp.tool_pose(pose), hand,
                                          self.rng, steps=3)
                    if down.path is None or not self._carried_free(inward.path, body, grasp):
                        continue
                    path = np.vstack([inward.path, down.path[1:]])
                    found = (_conf(self.robot, start), _trajectory(self.robot, path))
                    break
            yield found

    def _carried_free(self, path: np.ndarray, body: str, grasp: Grasp) -> bool:
        """``path`` with ``body`` held by ``grasp`` is collision-free."""
        robot = self.world.robot(self.robot)
        with self.world.preserved():
            robot.set_configuration(path[0])
            self.world.set_pose(body, _body_at(robot.tool_pose(), grasp))
            self.world.attach(body, self.robot)
            return self._checker().path_free(path)

    # ------------------------------------------------------------------ motions
    def plan_free_motion(self, q1: Conf, q2: Conf, fluents=()) -> Iterator:
        robot = self.world.robot(self.robot)
        while True:
            with self.world.preserved():
                self._apply(fluents)
                for attachment in self.world.held_by(self.robot):
                    self.world.detach(attachment.body)
                result = rrt_connect(self._checker(), q1.array(), q2.array(), robot.lower,
                                     robot.upper, self.rng, time_limit=self.motion_time,
                                     max_iterations=self.motion_iterations)
            yield (_trajectory(self.robot, result.path),) if result.ok else None

    def plan_holding_motion(self, q1: Conf, q2: Conf, body: str, grasp: Grasp,
                            fluents=()) -> Iterator:
        robot = self.world.robot(self.robot)
        while True:
            with self.world.preserved():
                self._apply(fluents)
                robot.set_configuration(q1.values)
                self.world.set_pose(body, _body_at(robot.tool_pose(), grasp))
                self.world.attach(body, self.robot)
                result = rrt_connect(self._checker(), q1.array(), q2.array(), robot.lower,
                                     robot.upper, self.rng, time_limit=self.motion_time,
                                     max_iterations=self.motion_iterations)
            yield ((_trajectory(self.robot, result.path, body, grasp),) if result.ok
                   else None)

    # ------------------------------------------------------------------ tests
    def cfree_pose_pose(self, b1: str, p1: Pose, b2: str, p2: Pose) -> bool:
        """Two bodies at these poses keep the margin."""
        if b1 == b2:
            return True
        with self.world.preserved():
            self.world.set_pose(b1, p1)
            self.world.set_pose(b2, p2)
            return not pb.getClosestPoints(self.world.body(b1).id, self.world.body(b2).id,
                                           self.margin, physicsClientId=self.world.client)

    def cfree_trajectory_pose(self, trajectory: Trajectory, body: str, pose: Pose) -> bool:
        """The trajectory (with what it holds) keeps clear of ``body`` at ``pose``."""
        if trajectory.holding == body:
            return True
        with self.world.preserved():
            self.world.set_pose(body, pose)
            robot = self.world.robot(trajectory.robot)
            if trajectory.holding is not None:
                if trajectory.grasp is None:
                    raise SimError(f"a trajectory holding {trajectory.holding} has no grasp")
                robot.set_configuration(trajectory.path[0])
                self.world.set_pose(trajectory.holding,
                                    _body_at(robot.tool_pose(), trajectory.grasp))
                self.world.attach(trajectory.holding, trajectory.robot)
            others = [n for n in self.world.bodies if n not in (body, trajectory.holding)]
            check = CollisionChecker(self.world, robot, margin=self.margin, ignore=others,
                                     self_collisions=False)
            return check.path_free(trajectory.array())


def _body_at(tool: Pose, grasp: Grasp) -> Pose:
    """Where the body is when the tool is at ``tool`` with ``grasp``."""
    return multiply(tool, invert(grasp.tool_in_body))
