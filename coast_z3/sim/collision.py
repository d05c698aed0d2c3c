"""Configuration collision checking for one arm, with what it holds, against everything else.

A check puts the arm at ``q`` (one ``resetJointStatesMultiDof``), moves the held objects
with the tool, and then asks PyBullet for exact distances only where bounding boxes say a
contact is possible: the arm's link AABBs (one call each) against the cached bounds of every
obstacle part and against each other for the self-collision pairs that can touch
(:meth:`Robot.self_collision_pairs`), all in one numpy overlap test. Obstacles are the fixed
bodies (each body one PyBullet query, its parts' bounds as the filter: "merged" geometry
without merging bodies), the movable bodies nobody holds, and the links of the other arms at
their current configurations. Held objects are checked against all of those and against the
holding arm except its hand. ``margin`` is the clearance every pair must keep.

The checker caches the obstacles' bounds when it is made, so it is valid while they stay
where they are: make one per motion query (that is what the streams do). A check leaves the
arm (and what it holds) at the configuration checked; wrap it in ``world.preserved()`` when
that matters.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pybullet as pb

from .motion import path_is_free
from .robot import Robot
from .world import World


class CollisionChecker:
    def __init__(self, world: World, robot: Robot | str, *, margin: float = 0.005,
                 ignore: Iterable[str] = (), self_collisions: bool = True) -> None:
        self.world = world
        self.robot = world.robot(robot) if isinstance(robot, str) else robot
        self.margin = margin
        self.client = world.client
        ignored = set(ignore)
        for name in ignored:
            world.body(name)  # a typo is an error, not a silently ignored obstacle
        self.held = [a.body for a in world.held_by(self.robot.name)]
        held = set(self.held)
        # obstacle parts: (PyBullet body, link or None, label) and their bounds
        targets: list[tuple[int, int | None, str]] = []
        lows, highs = [], []
        for name, info in sorted(world.bodies.items()):
            if name in ignored or name in held or name in world.attachments:
                continue  # what another arm holds moves with it: checked as part of that arm
            for low, high in world.part_aabbs(name):
                targets.append((info.id, None, name))
                lows.append(low)
                highs.append(high)
        for other in world.robots.values():
            if other is self.robot:
                continue
            for link in other.links:
                low, high = pb.getAABB(other.id, link, physicsClientId=self.client)
                targets.append((other.id, link, f"{other.name}:{link}"))
                lows.append(low)
                highs.append(high)
            for attachment in world.held_by(other.name):
                for low, high in world.part_aabbs(attachment.body):
                    targets.append((world.body(attachment.body).id, None, attachment.body))
                    lows.append(low)
                    highs.append(high)
        self.targets = targets
        self.low = np.array(lows).reshape(-1, 3) - margin
        self.high = np.array(highs).reshape(-1, 3) + margin
        self.links = list(self.robot.moving_links)
        self.pairs = list(self.robot.self_collision_pairs()) if self_collisions else []
        index = {link: i for i, link in enumerate(self.robot.links)}
        self._pair_a = np.array([index[a] for a, _ in self.pairs], dtype=int)
        self._pair_b = np.array([index[b] for _, b in self.pairs], dtype=int)
        self._held_ids = [world.body(name).id for name in self.held]
        self._arm_links_for_held = [link for link in self.robot.links
                                    if link not in self.robot.hand_links]
        self.checks = 0

    # ------------------------------------------------------------------ the check
    def _link_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        bounds = [pb.getAABB(self.robot.id, link, physicsClientId=self.client)
                  for link in self.robot.links]
        low = np.array([b[0] for b in bounds])
        high = np.array([b[1] for b in bounds])
        return low, high

    def _near(self, a_low, a_high, b_low, b_high) -> np.ndarray:
        """Pairs (i, j) whose boxes overlap (boxes already grown by the margin)."""
        overlap = np.all((a_low[:, None, :] <= b_high[None, :, :])
                         & (b_low[None, :, :] <= a_high[:, None, :]), axis=2)
        return np.argwhere(overlap)

    def _closest(self, body_a: int, body_b: int, link_a: int | None,
                 link_b: int | None) -> bool:
        """True when the two are closer than the margin."""
        kwargs = {}
        if link_a is not None:
            kwargs["linkIndexA"] = link_a
        if link_b is not None:
            kwargs["linkIndexB"] = link_b
        return bool(pb.getClosestPoints(body_a, body_b, self.margin, physicsClientId=self.client,
                                        **kwargs))

    def collisions(self, q, first_only: bool = False) -> list[tuple[str, str]]:
        """The pairs in contact (or closer than the margin) at ``q``, as labels."""
        self.checks += 1
        robot = self.robot
        robot.set_configuration(q)
        if self.held:
            self.world.carry(robot.name, q)
        found: list[tuple[str, str]] = []
        low, high = self._link_bounds()
        low, high = low - self.margin / 2, high + self.margin / 2
        links = robot.links
        if len(self.pairs):
            overlap = np.all((low[self._pair_a] <= high[self._pair_b])
                             & (low[self._pair_b] <= high[self._pair_a]), axis=1)
            for k in np.flatnonzero(overlap):
                a, b = self.pairs[k]
                if self._closest(robot.id, robot.id, a, b):
                    found.append((f"{robot.name}:{a}", f"{robot.name}:{b}"))
                    if first_only:
                        return found
        if len(self.targets):
            moving = slice(1, None)  # the base link never moves: its contacts are the scene's
            for i, j in self._near(low[moving], high[moving], self.low, self.high):
                body, link, label = self.targets[j]
                if self._closest(robot.id, body, links[i + 1], link):
                    found.append((f"{robot.name}:{links[i + 1]}", label))
                    if first_only:
                        return found
        for name, body in zip(self.held, self._held_ids):
            held_low, held_high = (np.array(v) for v in
                                   pb.getAABB(body, physicsClientId=self.client))
            held_low, held_high = held_low[None] - self.margin, held_high[None] + self.margin
            for _, j in self._near(held_low, held_high, self.low, self.high):
                target, link, label = self.targets[j]
                if self._closest(body, target, None, link):
                    found.append((name, label))
                    if first_only:
                        return found
            for link in self._arm_links_for_held:
                i = links.index(link)
                if (np.all(low[i] <= held_high[0]) and np.all(held_low[0] <= high[i])
                        and self._closest(body, robot.id, None, link)):
                    found.append((name, f"{robot.name}:{link}"))
                    if first_only:
                        return found
        return found

    def __call__(self, q) -> bool:
        """True when ``q`` is collision-free."""
        return not self.collisions(q, first_only=True)

    def path_free(self, path: np.ndarray, resolution: float = 0.02) -> bool:
        """Every configuration along the piecewise-linear ``path`` at joint-space steps of at
        most ``resolution`` radians is collision-free (an empty path trivially is)."""
        return path_is_free(self, path, resolution) if len(path) else True
