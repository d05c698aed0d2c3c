"""Motion planning in joint space: RRT-Connect, shortcutting, a final fine re-check, and
straight-line Cartesian moves for approach and retreat.

Every planner takes its ``rng`` (a ``numpy.random.Generator``) and a time budget, and returns
a :class:`MotionResult` with a reason when there is no path. A returned path has passed the
final check at ``recheck_resolution`` (finer than the planning resolution), so it is never a
colliding path: an unreachable goal gives no path, not a bad one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .geometry import Pose
from .robot import Robot

Check = Callable[[np.ndarray], bool]


@dataclass(frozen=True)
class MotionResult:
    path: np.ndarray | None  # (K, dof) waypoints, start and goal included
    reason: str = ""
    time_s: float = 0.0
    stats: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.path is not None


def _bisection_order(steps: int) -> list[int]:
    """1..steps with the end first, then midpoints of ever finer halves: a colliding segment
    is usually found after a few checks instead of halfway along it."""
    order, seen = [steps], {steps, 0}
    queue = [(0, steps)]
    while queue:
        low, high = queue.pop(0)
        if high - low < 2:
            continue
        middle = (low + high) // 2
        if middle not in seen:
            seen.add(middle)
            order.append(middle)
        queue += [(low, middle), (middle, high)]
    order += [i for i in range(1, steps) if i not in seen]
    return order


def _segment_free(check: Check, a: np.ndarray, b: np.ndarray, resolution: float) -> bool:
    """The segment a-b (a itself excluded) at steps of at most ``resolution`` is free."""
    steps = max(1, int(np.ceil(np.max(np.abs(b - a)) / resolution)))
    delta = (b - a) / steps
    return all(check(a + i * delta) for i in _bisection_order(steps))


def path_is_free(check: Check, path: np.ndarray, resolution: float) -> bool:
    """Every configuration of the piecewise-linear ``path`` at steps of at most
    ``resolution`` radians (per joint) passes ``check``."""
    if not len(path) or not check(path[0]):
        return False
    return all(_segment_free(check, a, b, resolution) for a, b in zip(path[:-1], path[1:]))


class _Tree:
    def __init__(self, root: np.ndarray, capacity: int = 4096) -> None:
        self.nodes = np.empty((capacity, len(root)))
        self.nodes[0] = root
        self.parent = [-1]
        self.size = 1

    def add(self, q: np.ndarray, parent: int) -> int:
        if self.size == len(self.nodes):
            self.nodes = np.vstack([self.nodes, np.empty_like(self.nodes)])
        self.nodes[self.size] = q
        self.parent.append(parent)
        self.size += 1
        return self.size - 1

    def nearest(self, q: np.ndarray) -> int:
        return int(np.argmin(np.sum((self.nodes[:self.size] - q) ** 2, axis=1)))

    def path_to(self, index: int) -> list[np.ndarray]:
        out = []
        while index >= 0:
            out.append(self.nodes[index])
            index = self.parent[index]
        return out[::-1]


def rrt_connect(check: Check, start, goal, lower, upper, rng: np.random.Generator, *,
                time_limit: float | None = None, step: float = 0.3, resolution: float = 0.05,
                recheck_resolution: float = 0.01, shortcut_time: float | None = None,
                max_iterations: int = 20000, shortcut_attempts: int = 60) -> MotionResult:
    """A collision-free path from ``start`` to ``goal`` (joint space, within the limits).

    Edges are checked at ``resolution``; the returned path has passed a re-check at
    ``recheck_resolution``. When a path fails the re-check (a thin obstacle slipped between
    two checked points), planning starts again at half the resolution in the time left, down
    to the re-check resolution itself, so the answer is a valid path or none.

    The budget is a count (``max_iterations`` tree extensions, ``shortcut_attempts``): the
    same ``rng`` gives the same path on any machine, however loaded. ``time_limit`` and
    ``shortcut_time`` add wall-clock caps, for callers that need a bound in seconds more than
    a reproducible answer."""
    if time_limit is None:
        time_limit = math.inf
    begin = time.perf_counter()
    attempts = []
    current = resolution
    while True:
        remaining = time_limit - (time.perf_counter() - begin)
        result = _rrt_connect(check, start, goal, lower, upper, rng, time_limit=remaining,
                              step=step, resolution=current,
                              recheck_resolution=recheck_resolution,
                              shortcut_time=shortcut_time, max_iterations=max_iterations,
                              shortcut_attempts=shortcut_attempts)
        attempts.append(current)
        if result.ok or result.reason != RECHECK_FAILED or current <= recheck_resolution:
            stats = dict(result.stats, resolutions=attempts)
            return MotionResult(result.path, result.reason, time.perf_counter() - begin,
                                stats)
        current = max(recheck_resolution, current / 2)


RECHECK_FAILED = "the path failed the fine re-check"


def _rrt_connect(check: Check, start, goal, lower, upper, rng: np.random.Generator, *,
                 time_limit: float, step: float, resolution: float,
                 recheck_resolution: float, shortcut_time: float | None,
                 max_iterations: int, shortcut_attempts: int) -> MotionResult:
    begin = time.perf_counter()
    deadline = begin + time_limit
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    for name, q in (("start", start), ("goal", goal)):
        if np.any(q < lower - 1e-9) or np.any(q > upper + 1e-9):
            return MotionResult(None, f"the {name} configuration is outside the joint limits")
        if not check(q):
            return MotionResult(None, f"the {name} configuration is in collision")
    if _segment_free(check, start, goal, resolution):
        path = np.array([start, goal])
        return _finish(check, path, rng, begin, deadline, shortcut_time, resolution,
                       recheck_resolution, {"iterations": 0, "nodes": 2}, shortcut_attempts)
    trees = (_Tree(start), _Tree(goal))
    iterations = 0
    while time.perf_counter() < deadline and iterations < max_iterations:
        iterations += 1
        grow, other = trees if iterations % 2 else trees[::-1]
        target = rng.uniform(lower, upper)
        new = _extend(grow, target, check, step, resolution)
        if new is None:
            continue
        # connect: the other tree steps toward the new node until it reaches it or hits
        q_new = grow.nodes[new]
        while True:
            reached = _extend(other, q_new, check, step, resolution)
            if reached is None:
                break
            if np.allclose(other.nodes[reached], q_new):
                first, second = grow.path_to(new), other.path_to(reached)
                if grow is trees[1]:
                    first, second = second, first
                path = np.array(first + second[::-1][1:])
                return _finish(check, path, rng, begin, deadline, shortcut_time, resolution,
                               recheck_resolution, {"iterations": iterations,
                                                    "nodes": trees[0].size + trees[1].size},
                               shortcut_attempts)
    why = "time limit" if time.perf_counter() >= deadline else "iteration limit"
    return MotionResult(None, f"no path found within the {why} ({iterations} iterations)",
                        time.perf_counter() - begin, {"iterations": iterations})


def _extend(tree: _Tree, target: np.ndarray, check: Check, step: float,
            resolution: float) -> int | None:
    near = tree.nearest(target)
    q_near = tree.nodes[near]
    delta = target - q_near
    distance = float(np.max(np.abs(delta)))
    if distance < 1e-9:
        return near
    q_new = target if distance <= step else q_near + delta * (step / distance)
    if not _segment_free(check, q_near, q_new, resolution):
        return None
    return tree.add(q_new, near)


def shortcut(check: Check, path: np.ndarray, rng: np.random.Generator, *,
             deadline: float = math.inf, resolution: float = 0.05,
             attempts: int = 60) -> np.ndarray:
    """Random shortcutting: replace the stretch between two random points of the path with a
    straight segment when that is collision-free; ``attempts`` tries, or fewer when
    ``deadline`` (a ``perf_counter`` time) comes first."""
    points = [np.asarray(q) for q in path]
    for _ in range(attempts):
        if len(points) < 3 or time.perf_counter() > deadline:
            break
        i, j = sorted(rng.choice(len(points), size=2, replace=False))
        if j - i < 2:
            continue
        if _segment_free(check, points[i], points[j], resolution):
            points = points[:i + 1] + points[j:]
    return np.array(points)


def _finish(check: Check, path: np.ndarray, rng: np.random.Generator, begin: float,
            deadline: float, shortcut_time: float | None, resolution: float,
            recheck_resolution: float, stats: dict, attempts: int) -> MotionResult:
    raw = len(path)
    cap = math.inf if shortcut_time is None else time.perf_counter() + shortcut_time
    path = shortcut(check, path, rng, deadline=min(deadline, cap), resolution=resolution,
                    attempts=attempts)
    if not path_is_free(check, path, recheck_resolution):
        return MotionResult(None, RECHECK_FAILED, time.perf_counter() - begin, stats)
    stats = dict(stats, waypoints_before_shortcut=raw, waypoints=len(path))
    return MotionResult(path, "", time.perf_counter() - begin, stats)


def cartesian_path(robot: Robot, start_q, end_pose: Pose, check: Check,
                   rng: np.random.Generator, *, steps: int = 10, resolution: float = 0.02,
                   max_joint_jump: float = 0.3) -> MotionResult:
    """A straight-line tool motion from the tool pose at ``start_q`` to ``end_pose`` (same
    orientation interpolated linearly in position), by IK at ``steps`` points seeded from the
    previous one; refused when IK jumps (a flip of the arm is not a straight line)."""
    begin = time.perf_counter()
    start_q = np.asarray(start_q, dtype=float)
    start = robot.tool_matrix(start_q)
    end = end_pose.matrix()
    path = [start_q]
    for t in np.linspace(0.0, 1.0, steps + 1)[1:]:
        target = end.copy()
        target[:3, 3] = (1 - t) * start[:3, 3] + t * end[:3, 3]
        solutions = robot.ik(target, rng, reference=path[-1])
        if not len(solutions):
            return MotionResult(None, f"no IK on the straight line at {t:.0%}",
                                time.perf_counter() - begin)
        q = solutions[0]
        if np.max(np.abs(q - path[-1])) > max_joint_jump:
            return MotionResult(None, "the straight line needs a jump in joint space",
                                time.perf_counter() - begin)
        path.append(q)
    path_array = np.array(path)
    if not path_is_free(check, path_array, resolution):
        return MotionResult(None, "the straight line collides", time.perf_counter() - begin)
    return MotionResult(path_array, "", time.perf_counter() - begin)
