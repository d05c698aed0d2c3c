"""Replay a Packing plan with physics (``--execute``) and, if asked, record it as a GIF.

The plan's trajectories run in a fresh world of the same problem through
:func:`coast_z3.sim.execute.replay`, as Shelf's do: each action follows its first motion
from home, the approach down, grasps or lets go, the approach back up and its second motion
back home. At the end every object must be within 2 cm of where the plan put it, every item
inside the box's walls and below the lid's plate, and the lid on the box.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...sim import fixtures
from ...sim.execute import ArmMotion, Execution, ExecutionReport, replay
from ...sim.world import World
from . import PackingScene, build_world
from .picture import SMALL_CAMERA


def motion(action) -> ArmMotion:
    """A pick's or a place's arguments as the arm's motion (one Panda)."""
    body, pose = action.args[0], action.args[1]
    approach, first, second = action.args[-3:]
    return ArmMotion(action.name == "pick", "panda", body, pose, first, approach, second)


def execute(kinds: tuple[str, ...], seed: int, plan: Sequence, gif: str | None = None
            ) -> Execution:
    """Run ``plan`` (actions with real values, as ``solve`` returns them) in physics."""
    world, scene = build_world(kinds, seed)
    with world:
        return replay(world, [motion(a) for a in plan],
                      {name: world.pose(name) for name in (*scene.items, scene.lid)},
                      camera=SMALL_CAMERA, gif=gif,
                      judge=lambda report: _packed(world, scene, report))


def _packed(world: World, scene: PackingScene, report: ExecutionReport) -> ExecutionReport:
    region = fixtures.inside(world, scene.box)
    closed = fixtures.closing_pose(world, scene.lid, scene.box)
    lid_off = float(np.linalg.norm(np.subtract(world.pose(scene.lid).position,
                                               closed.position)))
    if lid_off > 0.01:
        return ExecutionReport(False, f"the lid is not on the box ({lid_off:.3f} m off)",
                               report.errors)
    plate = world.part_aabbs(scene.lid)[fixtures.LID_PLATE][0][2]
    for name in scene.items:
        low, high = world.bounds(name)
        if (low[0] < region.low[0] - 1e-3 or high[0] > region.high[0] + 1e-3
                or low[1] < region.low[1] - 1e-3 or high[1] > region.high[1] + 1e-3
                or low[2] < region.z - 1e-3 or high[2] > plate + 1e-3):
            return ExecutionReport(False, f"{name} is not inside the closed box", report.errors)
    return ExecutionReport(True, f"all {len(scene.items)} items inside, the lid on",
                           report.errors)
