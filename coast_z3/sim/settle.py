"""A short physics check: do bodies stay where they are when the world is left to itself?

Planning moves bodies by resetting poses and never asks whether what it leaves behind is
stable. :func:`unsettled` answers that for a state: put the bodies where the state says,
take away the ones an action removes (a lid being lifted), step the physics for a fraction of
a second and report every body that moved more than a tolerance. A cube left on a lid that is
lifted falls; a block on a table does not. The world is restored afterwards.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
import pybullet as pb

from .geometry import Pose
from .world import World

#: where a removed body goes: far from everything, so that nothing rests on it
AWAY = (50.0, 50.0, 50.0)


def unsettled(world: World, poses: Mapping[str, Pose] | None = None, *,
              removed: Iterable[str] = (), steps: int = 60, tolerance: float = 0.01
              ) -> dict[str, float]:
    """Bodies that move more than ``tolerance`` metres in ``steps`` physics steps (240 a
    simulated second) with ``poses`` applied and ``removed`` taken away: body -> how far it
    moved. Empty when everything stays. Only movable bodies can move; what a robot holds is
    taken away too (it rests on nothing); everything is put back afterwards."""
    gone = set(removed) | set(world.attachments)  # held bodies are not resting anywhere
    with world.preserved():
        for name, pose in (poses or {}).items():
            world.set_pose(name, pose)
        for k, name in enumerate(sorted(gone)):  # apart from each other too
            world.set_pose(name, Pose((AWAY[0] + k, AWAY[1], AWAY[2])))
        watched = [n for n in world.movable() if n not in gone and n not in world.attachments]
        start = {n: np.array(world.pose(n).position) for n in watched}
        for _ in range(steps):
            pb.stepSimulation(physicsClientId=world.client)
        moved = {n: float(np.linalg.norm(np.array(world.pose(n).position) - start[n]))
                 for n in watched}
    return {n: d for n, d in moved.items() if d > tolerance}
