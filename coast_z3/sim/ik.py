"""Inverse kinematics by batched damped least squares from many seeds.

One seed of Jacobian-based IK on a 7-joint arm gets stuck at joint limits or in a bad basin
about two times in three (pybullet's own IK succeeds ~33 % of the time on random reachable
Panda targets: NOTES.md). Running a batch of seeds at once costs little more than one in
numpy, and almost always one of them converges. Solutions respect the joint limits (steps
are clipped into them) and are returned nearest-first to a reference configuration, so a
caller can take the first one that is also collision-free.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import rotation_error
from .kinematics import Chain


@dataclass(frozen=True, slots=True)
class IKOptions:
    seeds: int = 48
    iterations: int = 100
    position_tolerance: float = 1e-3  # metres
    rotation_tolerance: float = 1e-2  # radians
    damping: float = 0.05
    max_step: float = 0.5  # radians per iteration and joint
    extra_iterations: int = 3  # after the first seed converges, to let others finish too


def ik_solutions(chain: Chain, target: np.ndarray, rng: np.random.Generator, *,
                 base: np.ndarray | None = None, reference: np.ndarray | None = None,
                 seeds: np.ndarray | None = None, options: IKOptions | None = None
                 ) -> np.ndarray:
    """Configurations (K, dof) that put the tool at ``target`` (4x4, world frame), nearest
    to ``reference`` first; empty when no seed converges. ``seeds`` add to random ones."""
    options = options or IKOptions()
    lower, upper = chain.lower, chain.upper
    random = rng.uniform(lower, upper, size=(options.seeds, len(lower)))
    q = random if seeds is None else np.vstack([np.atleast_2d(seeds), random])
    q = np.clip(q, lower, upper)
    goal_position, goal_rotation = target[:3, 3], target[:3, :3]
    damping = options.damping ** 2 * np.eye(6)
    converged = np.zeros(len(q), dtype=bool)
    stop_at = options.iterations
    for iteration in range(options.iterations):
        tool, jac = chain.jacobian(q, base)
        error_position = goal_position - tool[:, :3, 3]
        error_rotation = rotation_error(goal_rotation, tool[:, :3, :3])
        converged = ((np.linalg.norm(error_position, axis=1) < options.position_tolerance)
                     & (np.linalg.norm(error_rotation, axis=1) < options.rotation_tolerance))
        if converged.any():
            stop_at = min(stop_at, iteration + options.extra_iterations)
            if iteration >= stop_at or converged.all():
                break
        error = np.concatenate([error_position, error_rotation], axis=1)
        # converged seeds stay where they are; the others keep descending
        error[converged] = 0.0
        jjt = jac @ np.swapaxes(jac, 1, 2) + damping
        step = np.swapaxes(jac, 1, 2) @ np.linalg.solve(jjt, error[..., None])
        step = np.clip(step[..., 0], -options.max_step, options.max_step)
        q = np.clip(q + step, lower, upper)
    solutions = q[converged]
    if reference is not None and len(solutions):
        solutions = solutions[np.argsort(np.linalg.norm(solutions - reference, axis=1))]
    return solutions
