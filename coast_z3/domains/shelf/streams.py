"""The Shelf stream map: the functions stream.pddl names, on :mod:`coast_z3.sim`.

Every failure here is geometric. A placement is sampled on a tile (the other blocks are left
out: whether a tile is taken is the symbolic ``Clear``); inverse kinematics solves for the
pre-grasp in front of the block and checks the straight-in approach with the blocks where the
state puts them (:meth:`MotionStreams.inverse_kinematics`); the motions between the home
configuration and the pre-grasp are RRT-Connect runs against the same blocks. A block standing
in front of a tile therefore makes IK or the approach collide: no stream looks at ``InFront``
or at any other symbolic fact.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ...sim.geometry import Pose, multiply
from ...sim.samplers import Grasp, Region, box_grasps, sample_placements
from ...sim.scenes import ShelfScene
from ...sim.streams import Conf, MotionStreams, Trajectory
from ...sim.world import World
from ...streams.generator import from_gen_fn

#: the gripper moves in +x into the shelf (its open side faces the robot at -x)
APPROACH = (1.0, 0.0, 0.0)
#: how far a placed block's centre may be from its tile's centre, in x (depth) and y: the
#: hand is 21.4 cm wide across its fingers and a tile 24 cm, so off-centre in y it touches a
#: side wall or the next block (measured: 1.5 cm towards the wall and IK found nothing)
PLACE_SLACK = (0.01, 0.001)
#: IK tries per draw and wrist turn: the one from home, then one batch of random seeds (a
#: third batch rarely found what two had not, and a blocked approach paid for all of them)
IK_ATTEMPTS = 2
HALF_TURN = Pose((0.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0))  # about the tool's z (approach) axis
BLOCK_HALF = 0.025  # sim.scenes.BLOCK: a region bounds the footprint, not the centre


@dataclass
class ShelfStreams:
    """The streams of one Shelf problem over its own world (kept for the problem's life)."""

    world: World
    scene: ShelfScene
    rng: np.random.Generator
    motion_time: float | None = None  # an optional wall-clock cap on each motion (seconds)

    def __post_init__(self) -> None:
        home = tuple(float(v) for v in self.world.robot("panda").configuration())
        self.motion = MotionStreams(self.world, self.rng, allowed_approaches=[APPROACH],
                                    yaws=(0.0,), motion_time=self.motion_time, ik_seed=home,
                                    ik_attempts=IK_ATTEMPTS)
        self.home = Conf(self.motion.robot, home)
        self.blocks = tuple(self.scene.blocks)

    def region(self, tile: str) -> Region:
        x, y = self.scene.tiles[tile]
        dx, dy = (BLOCK_HALF + slack for slack in PLACE_SLACK)
        return Region((x - dx, y - dy), (x + dx, y + dy), self.scene.floor_z, "shelf")

    # ------------------------------------------------------------------ samplers
    def sample_grasp(self, block: str) -> Iterator[tuple[Grasp]]:
        """The front grasp of ``block``. There are two (the fingers in either order, the
        wrist half a turn apart), but a block is symmetric under that half turn about the
        approach axis through its centre, so both hold it the same way: this yields the one
        whose hand orientation is nearest home, and inverse kinematics tries the other too
        (:meth:`inverse_kinematics`)."""
        robot = self.world.robot(self.motion.robot)
        home = robot.tool_matrix(self.home.values)[:3, :3]
        body = self.world.pose(block).matrix()

        def turn(grasp: Grasp) -> float:
            tool = (body @ grasp.tool_in_body.matrix())[:3, :3]
            return float(np.trace(home.T @ tool))

        grasps = box_grasps(self.world, block, allowed=[APPROACH])
        yield (max(grasps, key=turn),)

    def sample_place(self, block: str, tile: str) -> Iterator[tuple[Pose] | None]:
        """Poses of ``block`` resting near the centre of ``tile``. The other blocks are
        ignored: a tile holds one block, which the symbolic ``Clear`` keeps track of."""
        others = [b for b in self.blocks if b != block]
        for pose in sample_placements(self.world, block, self.region(tile), self.rng,
                                      yaws=(0.0,), ignore=others):
            yield None if pose is None else (pose,)

    # ------------------------------------------------------------------ kinematics, motions
    def inverse_kinematics(self, block: str, grasp: Grasp, pose: Pose, fluents=()
                           ) -> Iterator[tuple[Conf, Trajectory] | None]:
        """The pre-grasp configuration and the straight-in approach for ``grasp``, or for
        its half turn (the same hold on a block, see :meth:`sample_grasp`) when that has
        none this draw: each wrist turn reaches one side of the shelf's back row (measured:
        with one turn only, the back tiles at +y had no IK solution)."""
        turned = replace(grasp, tool_in_body=multiply(grasp.tool_in_body, HALF_TURN))
        first = self.motion.inverse_kinematics(block, pose, grasp, fluents=fluents)
        second = self.motion.inverse_kinematics(block, pose, turned, fluents=fluents)
        while True:
            found = next(first)
            yield found if found is not None else next(second)

    def plan_free_motion(self, block: str, pose: Pose, grasp: Grasp, q: Conf,
                         approach: Trajectory, fluents=()) -> Iterator[tuple[Trajectory] | None]:
        """Home to ``q`` with the hand empty and ``block`` at ``pose``: before a pick the
        block stands there; after a place it has just been put there."""
        del grasp, approach
        yield from self.motion.plan_free_motion(self.home, q,
                                                fluents=_with(fluents, block, pose))

    def plan_holding_motion(self, block: str, pose: Pose, grasp: Grasp, q: Conf,
                            approach: Trajectory, fluents=()
                            ) -> Iterator[tuple[Trajectory] | None]:
        """Home to ``q`` holding ``block`` with ``grasp`` (the others where the state puts
        them)."""
        del pose, approach
        yield from self.motion.plan_holding_motion(self.home, q, block, grasp,
                                                   fluents=_without(fluents, block))

    def stream_map(self) -> dict:
        return {"sample-grasp": from_gen_fn(self.sample_grasp),
                "sample-place": from_gen_fn(self.sample_place),
                "inverse-kinematics": from_gen_fn(self.inverse_kinematics),
                "plan-free-motion": from_gen_fn(self.plan_free_motion),
                "plan-holding-motion": from_gen_fn(self.plan_holding_motion)}


def _with(fluents: Sequence, block: str, pose: Pose) -> list:
    return _without(fluents, block) + [("atpose", block, pose)]


def _without(fluents: Sequence, block: str) -> list:
    return [f for f in fluents or () if not (str(f[0]).lower() == "atpose" and f[1] == block)]
