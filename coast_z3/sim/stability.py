"""A short physics check: does anything move when physics runs for a moment?

Samplers place a body by resetting its pose, and planning takes bodies away by picking them,
which says nothing about whether what is left would stay: a block set half over the edge of
another one, a lid resting on something that sticks out, an ingredient left on a lid that is
lifted, all fall or tip the moment gravity acts. :func:`check_stability` answers it for a
state: put the bodies where ``poses`` says, take away the ``removed`` ones (a body being
lifted) and whatever a robot holds (it rests on nothing), let gravity act for ``duration``
simulated seconds and report which of the checked bodies moved more than ``tolerance``
metres or turned more than ``max_turn`` radians. The checked bodies are the ones named, every
other movable body held where it is (the question is about those bodies only); or, with no
names, every movable body left. The robots are held at their configuration (the arm is not
part of the question). The world is put back as it was, velocities included.

A stream uses it as a filter (Packing: a placement that falls; Cooking: a pick that drops
what rested on the body), so the failure it reports is physical, never a rule about what may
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
#: where a removed body goes: far from everything (and from each other), so that nothing
#: rests on it
AWAY = (50.0, 50.0, 50.0)


@dataclass(frozen=True, slots=True)
class StabilityReport:
    """``stable`` when every checked body stayed; ``fell`` the ones that did not (in the
    order checked); ``moved`` is each checked body's displacement (metres), ``turned`` its
    rotation (radians); ``reason`` says which fell furthest."""

    stable: bool
    moved: Mapping[str, float]
    turned: Mapping[str, float]
    reason: str
    fell: tuple[str, ...] = ()


def check_stability(world: World, bodies: Sequence[str] | None = None, *,
                    poses: Iterable[tuple[str, Pose]] = (), removed: Iterable[str] = (),
                    duration: float = 0.3, tolerance: float = 0.01, max_turn: float = 0.1
                    ) -> StabilityReport:
    """Put each ``(body, pose)`` of ``poses`` there, take ``removed`` and every held body
    away, then step physics for ``duration`` seconds with ``bodies`` free (``None``: every
    movable body left) and every other movable body held in place, and report whether the
    free ones stayed (within ``tolerance`` m and ``max_turn`` rad of where they started).
    Fixed bodies and robots do not move either. Leaves the world as it found it."""
    gone = list(dict.fromkeys([*removed, *world.attachments]))
    for name in [*(bodies or ()), *gone]:
        world.body(name)  # a typo is an error, not a body that trivially stayed
    if bodies is None:
        checked = [n for n in world.movable() if n not in gone]
    else:
        checked = [n for n in dict.fromkeys(bodies) if n not in gone]
    with world.preserved():
        for name, pose in poses:
            world.set_pose(name, pose)
        for k, name in enumerate(sorted(gone)):
            world.set_pose(name, Pose((AWAY[0] + k, AWAY[1], AWAY[2])))
        start = {name: world.pose(name) for name in checked}
        frozen = [(name, info.id, world.pose(name)) for name, info in world.bodies.items()
                  if not info.fixed and name not in start and name not in gone]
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
    bad = tuple(n for n in checked if moved[n] > tolerance or turned[n] > max_turn)
    if not bad:
        return StabilityReport(True, moved, turned, "every body stayed")
    worst = max(bad, key=lambda n: moved[n])
    return StabilityReport(False, moved, turned,
                           f"{worst} fell: it moved {moved[worst]:.3f} m and turned "
                           f"{np.degrees(turned[worst]):.0f} deg in {duration:g} s", bad)


def _angle(a: Pose, b: Pose) -> float:
    """The rotation angle between two orientations (radians)."""
    dot = abs(float(np.dot(a.orientation, b.orientation)))
    return float(2.0 * np.arccos(min(1.0, dot)))
