"""Replay a Shelf plan with physics (``--execute``) and, if asked, record it as a GIF.

The plan's trajectories run in a fresh world of the same problem through
:func:`coast_z3.sim.execute.replay`: position control along each path, a fixed constraint
for a grasp, gravity when a block is let go. A pick follows its free motion from home, the
approach in, grasps, the approach back out, and its holding motion back home; a place is the
mirror image. At the end every block must be within 2 cm of where the plan put it, and the red
block on the goal tile.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...sim.execute import ArmMotion, Execution, ExecutionReport, replay
from ...sim.scenes import ShelfScene
from ...sim.world import World
from . import GOAL_BLOCK, GOAL_TILE, build_world
from .picture import SMALL_CAMERA


def motion(action) -> ArmMotion:
    """A pick's or a place's arguments as the arm's motion (one Panda)."""
    block, pose, _tile, _grasp, _q, approach, first, second = action.args
    return ArmMotion(action.name == "pick", "panda", block, pose, first, approach, second)


def execute(blocks: int, seed: int, plan: Sequence, gif: str | None = None) -> Execution:
    """Run ``plan`` (actions with real values, as ``solve`` returns them) in physics."""
    world, scene = build_world(blocks, seed)
    with world:  # no tile labels in the GIF: at this size they would cover the blocks
        return replay(world, [motion(a) for a in plan],
                      {block: world.pose(block) for block in scene.blocks},
                      camera=SMALL_CAMERA, gif=gif,
                      judge=lambda report: _goal(world, scene, report))


def _goal(world: World, scene: ShelfScene, report: ExecutionReport) -> ExecutionReport:
    x, y = scene.tiles[GOAL_TILE]
    position = np.array(world.pose(GOAL_BLOCK).position)
    off = float(np.hypot(position[0] - x, position[1] - y))
    if off > 0.04 or position[2] < scene.floor_z:
        return ExecutionReport(False, f"{GOAL_BLOCK} is not on {GOAL_TILE} ({off:.3f} m from "
                                      "its centre)", report.errors)
    return ExecutionReport(True, f"every block where planned; {GOAL_BLOCK} on {GOAL_TILE}",
                           report.errors)
