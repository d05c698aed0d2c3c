"""Replay a Cooking plan with physics (``--execute``) and, if asked, record it as a GIF.

The plan's arm plans run in a fresh world of the same problem through
:class:`coast_z3.sim.execute.Executor`, the waiting arm held at home under position control.
A pick follows its motion from home, the approach down, grasps, the approach back up and its
motion home; a place is the mirror image. The cooking is read off the physics, not the plan:
an ingredient that comes to rest inside the left pot is fried, and every ingredient inside the
right pot when a lid comes to rest on it is steamed. At the end every body must be within
2 cm of where the plan put it, and each ingredient on its goal plate, cooked as the goal asks
(raw: never fried nor steamed).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...sim.execute import ExecutionReport, Executor
from ...sim.world import World
from . import ARMS, build_world
from .picture import SMALL_CAMERA
from .scene import FRYER, PLATE_DIAMETER, POT_DIAMETER, STEAMER

FRAME_EVERY = 150  # physics steps between GIF frames (240 steps are one simulated second)


@dataclass(frozen=True, slots=True)
class Execution:
    ok: bool
    reason: str
    frames: int = 0
    fried: tuple[str, ...] = ()
    steamed: tuple[str, ...] = ()


def inside_pot(world: World, body: str, pot: str) -> bool:
    """``body`` rests within ``pot``'s ring, below its rim."""
    x, y, z = world.pose(body).position
    px, py, _ = world.pose(pot).position
    rim = float(world.bounds(pot)[1][2])
    return bool(np.hypot(x - px, y - py) < POT_DIAMETER / 2 and z < rim)


def on_plate(world: World, body: str, plate: str) -> bool:
    """``body`` rests on ``plate``: over its disc, within a few centimetres of its top."""
    x, y, _ = world.pose(body).position
    px, py, _ = world.pose(plate).position
    bottom = float(world.bounds(body)[0][2])
    top = float(world.bounds(plate)[1][2])
    return bool(np.hypot(x - px, y - py) < PLATE_DIAMETER / 2 and -0.01 < bottom - top < 0.02)


def execute(ingredients: int, seed: int, plan: Sequence, gif: str | None = None) -> Execution:
    """Run ``plan`` (actions with real values, as ``solve`` returns them) in physics."""
    from PIL import Image

    from ..shelf.execute import _write_gif

    world, scene, task = build_world(ingredients, seed)
    frames: list = []
    fried: set[str] = set()
    steamed: set[str] = set()
    food = [name for name, _ in task.start]
    try:
        def record() -> None:
            frames.append(Image.fromarray(world.render(SMALL_CAMERA)))

        executor = Executor(world, observer=record if gif else None,
                            observe_every=FRAME_EVERY if gif else 0)
        for arm in ARMS:
            executor.hold(arm)
        if gif:
            record()
        expected = {name: world.pose(name) for name in world.movable()}
        for action in plan:
            arm, body, pose, _surface, _grasp, command = action.args
            executor.follow(command.to)
            executor.follow(command.approach)
            if action.name == "pick":
                executor.grasp(arm, body)
                expected.pop(body, None)
            else:
                executor.release(body)
                expected[body] = pose
                fried.update(i for i in food if inside_pot(world, i, FRYER))
                lid_on = world.body(body).category == "lid" and world.support(body) == STEAMER
                if lid_on:
                    steamed.update(i for i in food if inside_pot(world, i, STEAMER))
            executor.follow(command.approach.reverse())
            executor.follow(command.back.reverse())
            executor.hold(arm)
        executor.settle()
        if gif:
            record()
        report = executor.check(expected)
        report = _goal(world, task, report, fried, steamed)
    finally:
        world.close()
    if gif:
        _write_gif(frames, gif)
    return Execution(report.ok, report.reason, len(frames), tuple(sorted(fried)),
                     tuple(sorted(steamed)))


def _goal(world: World, task, report: ExecutionReport, fried: set[str],
          steamed: set[str]) -> ExecutionReport:
    if not report.ok:
        return report
    for name, state, plate in task.goal:
        if not on_plate(world, name, plate):
            return ExecutionReport(False, f"{name} is not on {plate}", report.errors)
        cooked = {"fried": name in fried, "steamed": name in steamed,
                  "raw": name not in fried and name not in steamed}[state]
        if not cooked:
            got = ", ".join(s for s, on in (("fried", name in fried),
                                            ("steamed", name in steamed)) if on) or "raw"
            return ExecutionReport(False, f"{name} should be {state}, is {got}", report.errors)
    return ExecutionReport(True, "every body where planned; every ingredient on its plate, "
                                 "cooked as asked", report.errors)
