"""Replay a Packing plan with physics (``--execute``) and, if asked, record it as a GIF.

The plan's trajectories run in a fresh world of the same problem through
:class:`coast_z3.sim.execute.Executor`, as Shelf's do: each action follows its first motion
from home, the approach down, grasps or lets go, the approach back up and its second motion
back home. At the end every object must be within 2 cm of where the plan put it, every item
inside the box's walls and below the lid's plate, and the lid on the box.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...sim import fixtures
from ...sim.execute import ExecutionReport, Executor
from ...sim.world import World
from . import PackingScene, build_world
from .picture import SMALL_CAMERA

FRAME_EVERY = 150  # physics steps between GIF frames (240 steps are one simulated second)


@dataclass(frozen=True, slots=True)
class Execution:
    ok: bool
    reason: str
    frames: int = 0


def execute(kinds: tuple[str, ...], seed: int, plan: Sequence, gif: str | None = None
            ) -> Execution:
    """Run ``plan`` (actions with real values, as ``solve`` returns them) in physics."""
    from PIL import Image

    world, scene = build_world(kinds, seed)
    frames: list = []
    try:
        def record() -> None:
            frames.append(Image.fromarray(world.render(SMALL_CAMERA)))

        executor = Executor(world, observer=record if gif else None,
                            observe_every=FRAME_EVERY if gif else 0)
        if gif:
            record()
        expected = {name: world.pose(name) for name in (*scene.items, scene.lid)}
        for action in plan:
            body, pose = action.args[0], action.args[1]
            approach, first, second = action.args[-3:]
            executor.follow(first)
            executor.follow(approach)
            if action.name == "pick":
                executor.grasp("panda", body)
                expected.pop(body, None)
            else:
                executor.release(body)
                expected[body] = pose
            executor.follow(approach.reverse())
            executor.follow(second.reverse())
        executor.settle()
        if gif:
            record()
        report = _packed(world, scene, executor.check(expected))
    finally:
        world.close()
    if gif:
        from ..shelf.execute import _write_gif

        _write_gif(frames, gif)
    return Execution(report.ok, report.reason, len(frames))


def _packed(world: World, scene: PackingScene, report: ExecutionReport) -> ExecutionReport:
    if not report.ok:
        return report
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
