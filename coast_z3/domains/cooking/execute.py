"""Replay a Cooking plan with physics (``--execute``) and, if asked, record it as a GIF.

The plan's arm plans run in a fresh world of the same problem through
:func:`coast_z3.sim.execute.replay`, the waiting arm held at home under position control.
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

from ...sim.execute import ArmMotion, Execution, ExecutionReport, replay
from ...sim.world import World
from . import ARMS, Task, build_world
from .picture import SMALL_CAMERA
from .scene import FRYER, PLATE_DIAMETER, POT_DIAMETER, STEAMER


@dataclass(frozen=True, slots=True)
class CookingExecution(Execution):
    """The replay's verdict and what the physics cooked: the ingredients that came to rest
    in the fryer, and those in the steamer when a lid came to rest on it."""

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


def motion(action) -> ArmMotion:
    """A pick's or a place's arguments as its arm's motion (the stream's ``ArmPlan``)."""
    arm, body, pose, _surface, _grasp, command = action.args
    return ArmMotion(action.name == "pick", arm, body, pose, command.to, command.approach,
                     command.back)


def execute(ingredients: int, seed: int, plan: Sequence, gif: str | None = None
            ) -> CookingExecution:
    """Run ``plan`` (actions with real values, as ``solve`` returns them) in physics."""
    world, scene, task = build_world(ingredients, seed)
    fried: set[str] = set()
    steamed: set[str] = set()
    food = [name for name, _ in task.start]

    def cook(placed: ArmMotion) -> None:  # read off the physics right after each release
        fried.update(i for i in food if inside_pot(world, i, FRYER))
        lid_on = world.body(placed.body).category == "lid" and \
            world.support(placed.body) == STEAMER
        if lid_on:
            steamed.update(i for i in food if inside_pot(world, i, STEAMER))

    with world:
        run = replay(world, [motion(a) for a in plan],
                     {name: world.pose(name) for name in world.movable()},
                     camera=SMALL_CAMERA, gif=gif, hold=ARMS, released=cook,
                     judge=lambda report: _goal(world, task, report, fried, steamed))
    return CookingExecution(run.ok, run.reason, run.frames, tuple(sorted(fried)),
                            tuple(sorted(steamed)))


def _goal(world: World, task: Task, report: ExecutionReport, fried: set[str],
          steamed: set[str]) -> ExecutionReport:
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
