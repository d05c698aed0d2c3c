"""A short physics check: put bodies where a plan says, step physics briefly, did they stay?

Samplers place a body by resetting its pose, which says nothing about whether it would stay
there: a block set half over the edge of another one, or a lid resting on something that
sticks out, falls or tips the moment gravity acts. :func:`check_stability` lets gravity act
for ``duration`` simulated seconds on the bodies given (everything else movable is frozen
where it is, so the question is about those bodies only) and reports which of them moved more
than ``tolerance`` metres or turned more than ``max_turn`` radians. It works inside
``world.preserved()``: the world is put back as it was, velocities included. A stream uses it
as a filter, so the failure it reports is physical (a fall), never a rule about what may
stand on what.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from .geometry import Pose
from .world import World

TIME_STEP = 1.0 / 240.0  # PyBullet's default step


@dataclass(frozen=True, slots=True)
class StabilityReport:
    """``stable`` when every checked body stayed; ``moved`` is each one's displacement
    (metres), ``turned`` its rotation (radians); ``reason`` says which fell first."""

    stable: bool
    moved: Mapping[str, float]
    turned: Mapping[str, float]
    reason: str


def check_stability(world: World, bodies: Sequence[str], *,
                    poses: Iterable[tuple[str, Pose]] = (), duration: float = 0.3,
                    tolerance: float = 0.01, max_turn: float = 0.1) -> StabilityReport:
    """Put each ``(body, pose)`` of ``poses`` there, then step physics for ``duration``
    seconds with ``bodies`` free and every other movable body held in place, and report
    whether ``bodies`` stayed (within ``tolerance`` m and ``max_turn`` rad of where they
    started). Fixed bodies and robots do not move either (the arm is not part of the
    question). Leaves the world as it found it."""
    checked = list(dict.fromkeys(bodies))
    for name in checked:
        world.body(name)  # a typo is an error, not a body that trivially stayed
    with world.preserved():
        for name, pose in poses:
            world.set_pose(name, pose)
        start = {name: world.pose(name) for name in checked}
        frozen = [(name, info.id, world.pose(name)) for name, info in world.bodies.items()
                  if not info.fixed and name not in start]
        masses = {}
        for name, body, _ in frozen:  # mass 0 makes PyBullet treat a body as static
            masses[name] = pb.getDynamicsInfo(body, -1, physicsClientId=world.client)[0]
            pb.changeDynamics(body, -1, mass=0.0, physicsClientId=world.client)
        robots = {name: robot.configuration() for name, robot in world.robots.items()}
        try:
            for _ in range(max(1, int(round(duration / TIME_STEP)))):
                pb.stepSimulation(physicsClientId=world.client)
                for name, q in robots.items():  # the arm stays put (no motors are running)
                    world.robots[name].set_configuration(q)
            moved = {name: float(np.linalg.norm(np.subtract(world.pose(name).position,
                                                            start[name].position)))
                     for name in checked}
            turned = {name: _angle(world.pose(name), start[name]) for name in checked}
        finally:
            for name, body, pose in frozen:
                pb.changeDynamics(body, -1, mass=masses[name], physicsClientId=world.client)
                world.set_pose(name, pose)
    bad = [n for n in checked if moved[n] > tolerance or turned[n] > max_turn]
    if not bad:
        return StabilityReport(True, moved, turned, "every body stayed")
    worst = max(bad, key=lambda n: moved[n])
    return StabilityReport(False, moved, turned,
                           f"{worst} fell: it moved {moved[worst]:.3f} m and turned "
                           f"{np.degrees(turned[worst]):.0f} deg in {duration:g} s")


def _angle(a: Pose, b: Pose) -> float:
    """The rotation angle between two orientations (radians)."""
    dot = abs(float(np.dot(a.orientation, b.orientation)))
    return float(2.0 * np.arccos(min(1.0, dot)))
