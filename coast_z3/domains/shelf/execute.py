"""Replay a Shelf plan with physics (``--execute``) and, if asked, record it as a GIF.

The plan's trajectories run in a fresh world of the same problem through
:class:`coast_z3.sim.execute.Executor`: position control along each path, a fixed constraint
for a grasp, gravity when a block is let go. A pick follows its free motion from home, the
approach in, grasps, the approach back out, and its holding motion back home; a place is the
mirror image. At the end every block must be within 2 cm of where the plan put it, and the red
block on the goal tile.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...sim.execute import ExecutionReport, Executor
from . import GOAL_BLOCK, GOAL_TILE, build_world
from .picture import SMALL_CAMERA

FRAME_EVERY = 150  # physics steps between GIF frames (240 steps are one simulated second)


@dataclass(frozen=True, slots=True)
class Execution:
    ok: bool
    reason: str
    frames: int = 0


def execute(blocks: int, seed: int, plan: Sequence, gif: str | None = None) -> Execution:
    """Run ``plan`` (actions with real values, as ``solve`` returns them) in physics."""
    from PIL import Image

    world, scene = build_world(blocks, seed)
    frames: list = []
    try:
        def record() -> None:  # no tile labels: at this size they would cover the blocks
            frames.append(Image.fromarray(world.render(SMALL_CAMERA)))

        executor = Executor(world, observer=record if gif else None,
                            observe_every=FRAME_EVERY if gif else 0)
        if gif:
            record()
        expected = {block: world.pose(block) for block in scene.blocks}
        for action in plan:
            block, pose, _tile, _grasp, _q, approach, first, second = action.args
            executor.follow(first)
            executor.follow(approach)
            if action.name == "pick":
                executor.grasp("panda", block)
                expected.pop(block, None)
            else:
                executor.release(block)
                expected[block] = pose
            executor.follow(approach.reverse())
            executor.follow(second.reverse())
        executor.settle()
        if gif:
            record()
        report = executor.check(expected)
        report = _goal(world, scene, report)
    finally:
        world.close()
    if gif:
        _write_gif(frames, gif)
    return Execution(report.ok, report.reason, len(frames))


def _goal(world, scene, report: ExecutionReport) -> ExecutionReport:
    if not report.ok:
        return report
    x, y = scene.tiles[GOAL_TILE]
    position = np.array(world.pose(GOAL_BLOCK).position)
    off = float(np.hypot(position[0] - x, position[1] - y))
    if off > 0.04 or position[2] < scene.floor_z:
        return ExecutionReport(False, f"{GOAL_BLOCK} is not on {GOAL_TILE} ({off:.3f} m from "
                                      "its centre)", report.errors)
    return ExecutionReport(True, f"every block where planned; {GOAL_BLOCK} on {GOAL_TILE}",
                           report.errors)


def _write_gif(frames: list, path: str) -> None:
    from ...errors import CoastZ3Error

    if not frames:
        return
    try:
        frames[0].save(path, save_all=True, append_images=frames[1:], duration=80, loop=0,
                       optimize=False)
    except OSError as error:
        raise CoastZ3Error(f"cannot write {path}: {error.strerror}") from None
