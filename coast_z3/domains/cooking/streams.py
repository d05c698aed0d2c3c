"""The Cooking stream map: the functions stream.pddl names, on :mod:`coast_z3.sim`.

Each arm has its own :class:`MotionStreams`; while one arm moves, the other stands at its
home configuration (every action starts and ends there) and is an obstacle like any other
body, together with what it holds. Every failure here is geometric or physical, none reads a
symbolic fact:

- a placement is sampled on the surface's top (a plate, a pot's floor, a lid's disc, a patch
  of table) with the bodies where the state puts them, so a lid lying on a plate leaves no
  room on it and a lid's knob is in the way of a second lid;
- ``plan-pick`` and ``plan-place`` solve inverse kinematics for a grasp from above and the
  straight-down approach with the bodies where the state puts them (a lid on a pot is in the
  way of the hand going in; a surface beyond the arm's reach has no solution), then plan the
  arm's motions from home and back (RRT-Connect);
- ``plan-pick`` also lets the physics run for a quarter of a second with the picked body
  taken away (:func:`coast_z3.sim.stability.check_stability` with ``removed``): what rested
  on it falls, and a pick that drops something fails.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ...sim.geometry import Pose, multiply
from ...sim.samplers import Grasp, Region, box_grasps, sample_placements
from ...sim.stability import check_stability
from ...sim.streams import Conf, MotionStreams, Trajectory
from ...sim.world import World
from ...streams.generator import from_gen_fn
from .scene import INGREDIENT, LID_DIAMETER, CookingScene

DOWN = (0.0, 0.0, -1.0)  # every grasp comes from above: the hand moves down onto the object
KNOB_PART = 1  # sim.fixtures.add_lid: part 0 is the disc, part 1 the knob grasped
#: the inverse kinematics tries per draw and wrist turn (the seed from home, then one batch)
IK_ATTEMPTS = 2
#: a cube (an ingredient, a lid's knob) is the same under a quarter turn about the vertical:
#: the grasp's wrist turns IK tries in turn (one side's turn may collide with a neighbour)
TURNS = tuple(Pose((0.0, 0.0, 0.0), (0.0, 0.0, float(np.sin(a / 2)), float(np.cos(a / 2))))
              for a in (0.0, np.pi / 2))
#: how far a lid's centre may be from the centre of what it is put on (it covers a plate or
#: a pot whole), and an ingredient's footprint from a round surface's edge
LID_SLACK, EDGE = 0.005, 0.005
#: where an ingredient's centre may be in a pot: one of its two halves, 3.5-7 cm from the
#: centre in x and within 1.5 cm of it in y. The hand is 20 cm long across its fingers and
#: the pot 32 cm across: with the fingers closing along y (one of the grasp's two wrist
#: turns) the hand fits 7 cm off centre in x (it hits the wall further out: 4 cm off centre
#: in a 20 cm pot, every IK solution had the hand in the wall), and two ingredients, one in
#: each half, are 7 cm apart: room for a finger. Anywhere within 5 cm of the centre, one
#: ingredient in the middle left no room for a second (a refinement failure of viz-coast with
#: the reference file on problem 7).
POT_HALF = ((0.035, 0.07), (-0.015, 0.015))
#: an ingredient keeps 2.5 cm from other ingredients: room for a finger (in a 26 cm pot with
#: ingredients 2 cm apart, 5 of 10 picks of the second one found no collision-free grasp)
FINGER_ROOM = {"ingredient": 0.025}
#: the fingers close 1.5 cm below a cube's top (0.5 cm above an ingredient's centre): at its
#: centre the fingertips came within the collision margin of the plate under it
GRASP_DEPTH = 0.015
LIFT_CHECK_S = 0.25  # simulated seconds of the lifting check (60 physics steps)
#: an ingredient on a plate or a lid stands on a ring around its centre (metres from it, the
#: cube's centre): a plate (26 cm) holds three 4 cm cubes there with room for a finger, a lid
#: (34 cm) keeps them off its knob. Sampled uniformly over the square inscribed in the disc,
#: one ingredient near the middle of the middle plate left no room for a second (viz-coast,
#: reference file, problem 8: a refinement failure at sample-place)
RINGS = {"plate": (0.055, 0.07), "lid": (0.065, 0.09)}


@dataclass(frozen=True, slots=True)
class ArmPlan:
    """What one pick or place does with one arm: from home to the pre-grasp ``q``
    (``to``), the straight approach in and back (``approach``), and from ``q`` home again
    (``back``, stored from home as the motion planner found it: executed reversed)."""

    arm: str
    q: Conf
    approach: Trajectory
    to: Trajectory
    back: Trajectory


@dataclass
class CookingStreams:
    """The streams of one Cooking problem over its own world (kept for the problem's life)."""

    world: World
    scene: CookingScene
    rng: np.random.Generator
    homes: dict[str, tuple[float, ...]]
    motion_time: float | None = None

    def __post_init__(self) -> None:
        self.motion = {arm: MotionStreams(self.world, self.rng, robot=arm,
                                          allowed_approaches=[DOWN], motion_time=self.motion_time,
                                          ik_seed=home, ik_attempts=IK_ATTEMPTS)
                       for arm, home in self.homes.items()}
        self.home = {arm: Conf(arm, home) for arm, home in self.homes.items()}

    # ------------------------------------------------------------------ regions
    def region(self, body: str, surface: str, half_index: int = 0) -> Region:
        """Where ``body``'s footprint may go on ``surface`` (with the bodies where the
        state put them). A lid covers what it is put on: its centre within a few
        millimetres of a plate's or a pot's centre or of another lid's (then the knob is in
        its way), anywhere on a table patch. An ingredient stands on the square inscribed
        in a plate's or a lid's disc, or in one half of a pot's floor (``half_index`` 0 or
        1, :data:`POT_HALF`)."""
        lid = self.world.body(body).category == "lid"
        if surface in self.scene.table_areas:
            area = self.scene.table_areas[surface]
            grow = LID_DIAMETER / 2 if lid else INGREDIENT[0] / 2
            return Region((area.low[0] - grow, area.low[1] - grow),
                          (area.high[0] + grow, area.high[1] + grow), area.z, "table")
        info = self.world.body(surface)
        x, y, _ = self.world.pose(surface).position
        if info.category == "pot":
            top = float(self.world.bounds(surface)[1][2])
            if lid:
                return _centred(x, y, LID_DIAMETER / 2 + LID_SLACK, top, surface)
            from ...sim.fixtures import inside

            floor = inside(self.world, surface)
            (near, far), (low_y, high_y) = POT_HALF
            half = INGREDIENT[0] / 2
            side = 1.0 if half_index == 0 else -1.0
            xs = sorted((x + side * near, x + side * far))
            return Region((xs[0] - half, y + low_y - half), (xs[1] + half, y + high_y + half),
                          floor.z, floor.support)
        disc_top = float(self.world.part_aabbs(surface)[0][1][2])
        if lid:
            return _centred(x, y, LID_DIAMETER / 2 + LID_SLACK, disc_top, surface)
        half = info.parts[0].size[0] / 2 / np.sqrt(2) - EDGE
        return _centred(x, y, half, disc_top, surface)

    # ------------------------------------------------------------------ samplers
    def sample_grasp(self, body: str) -> Iterator[tuple[Grasp]]:
        """The grasp from above: an ingredient by its middle, a lid by its knob. One is
        enough: the others are quarter turns of it, which the kinematics tries itself."""
        part = KNOB_PART if self.world.body(body).category == "lid" else None
        grasps = box_grasps(self.world, body, allowed=[DOWN], part=part, depth=GRASP_DEPTH)
        yield (grasps[0],)

    def sample_place(self, body: str, surface: str, fluents=()) -> Iterator[tuple[Pose] | None]:
        """Poses of ``body`` resting on ``surface``, clear of every body where the state
        puts them (``body`` itself is in the hand)."""
        ingredient = self.world.body(body).category == "ingredient"
        room = FINGER_ROOM if ingredient else None
        ring = RINGS.get(self.world.body(surface).category) if ingredient and \
            surface in self.world.bodies else None
        while True:
            pose = None
            with self.world.preserved():
                self._state(fluents, skip=body)
                if ring is not None:
                    regions = [self._on_ring(body, surface, ring) for _ in range(30)]
                else:  # a pot's two halves, else the one region
                    regions = [self.region(body, surface, int(half)) for half in
                               self.rng.permutation(2)]
                for region in regions:
                    pose = next(sample_placements(self.world, body, region, self.rng,
                                                  yaws=(0.0,), attempts=1 if ring else 15,
                                                  clearance=room))
                    if pose is not None:
                        break
            yield None if pose is None else (pose,)

    def _on_ring(self, body: str, surface: str, ring: tuple[float, float]) -> Region:
        """A footprint-sized region at a random point of ``ring`` around ``surface``'s
        centre, on its top (a plate's or a lid's disc)."""
        x, y, _ = self.world.pose(surface).position
        radius = self.rng.uniform(*ring)
        angle = self.rng.uniform(-np.pi, np.pi)
        cx, cy = x + radius * np.cos(angle), y + radius * np.sin(angle)
        half = INGREDIENT[0] / 2 + 0.001
        top = float(self.world.part_aabbs(surface)[0][1][2])
        return Region((cx - half, cy - half), (cx + half, cy + half), top, surface)

    # ------------------------------------------------------------------ arm plans
    def plan_pick(self, arm: str, body: str, grasp: Grasp, pose: Pose, fluents=()
                  ) -> Iterator[tuple[ArmPlan] | None]:
        """The arm's way to take ``body`` from ``pose``: the body must lift off without
        dropping anything (a short physics check with it taken away), then IK and motions
        with the hand empty on the way in and holding it on the way out."""
        while True:
            with self.world.preserved():
                self._state(fluents, skip=body, arm=arm)
                self.world.set_pose(body, pose)
                lifted = check_stability(self.world, removed=[body], duration=LIFT_CHECK_S)
            if not lifted.stable:
                yield None
                continue
            yield self._plan(arm, body, grasp, pose, fluents, holding_in=False)

    def plan_place(self, arm: str, body: str, grasp: Grasp, pose: Pose, fluents=()
                   ) -> Iterator[tuple[ArmPlan] | None]:
        """The arm's way to put ``body`` down at ``pose``: holding it on the way in, the
        hand empty on the way out. The pose must still leave room for a finger to the
        other ingredients where this state puts them: a pose is sampled for the state of its
        first use, and a second visit to the same plate may find others beside it (problem
        23: the pick from there failed later)."""
        while True:
            if not self._room(body, pose, fluents):
                yield None
                continue
            yield self._plan(arm, body, grasp, pose, fluents, holding_in=True)

    def _room(self, body: str, pose: Pose, fluents) -> bool:
        """No other ingredient within the finger room of ``body`` at ``pose``."""
        import pybullet as pb

        if self.world.body(body).category != "ingredient":
            return True
        with self.world.preserved():
            self._state(fluents, skip=body)
            self.world.set_pose(body, pose)
            me = self.world.body(body).id
            return not any(
                pb.getClosestPoints(me, info.id, FINGER_ROOM["ingredient"] - 0.001,
                                    physicsClientId=self.world.client)
                for name, info in self.world.bodies.items()
                if name != body and info.category == "ingredient")

    def _plan(self, arm: str, body: str, grasp: Grasp, pose: Pose, fluents,
              holding_in: bool) -> tuple[ArmPlan] | None:
        motion = self.motion[arm]
        state = self._fluents(fluents, skip=body, arm=arm)
        found = None
        for turn in TURNS:
            turned = replace(grasp, tool_in_body=multiply(grasp.tool_in_body, turn))
            found = next(motion.inverse_kinematics(body, pose, turned, fluents=state))
            if found is not None:
                break
        if found is None:
            return None
        q, approach = found
        at = [*state, ("atpose", body, pose)]
        free = next(motion.plan_free_motion(self.home[arm], q, fluents=at))
        if free is None:
            return None
        held = next(motion.plan_holding_motion(self.home[arm], q, body, turned, fluents=state))
        if held is None:
            return None
        to, back = (held[0], free[0]) if holding_in else (free[0], held[0])
        return (ArmPlan(arm, q, approach, to, back),)

    # ------------------------------------------------------------------ the state
    def _fluents(self, fluents: Sequence, skip: str, arm: str | None = None) -> list:
        """The state's facts without ``skip``'s pose or grasp (the stream puts it itself) and
        without what ``arm`` holds (its hand is the one acting)."""
        out = []
        for fact in fluents or ():
            name = str(fact[0]).lower()
            if name == "atpose" and fact[1] == skip:
                continue
            if name == "atgrasp" and (fact[2] == skip or fact[1] == arm):
                continue
            out.append(fact)
        return out

    def _state(self, fluents: Sequence, skip: str, arm: str | None = None) -> None:
        """Put the bodies where the state says (inside a ``world.preserved()``)."""
        for robot, home in self.homes.items():
            self.world.robot(robot).set_configuration(home)
        self.motion[next(iter(self.motion))].apply(self._fluents(fluents, skip, arm))

    def stream_map(self) -> dict:
        return {"sample-grasp": from_gen_fn(self.sample_grasp),
                "sample-place": from_gen_fn(self.sample_place),
                "plan-pick": from_gen_fn(self.plan_pick),
                "plan-place": from_gen_fn(self.plan_place)}


def _centred(x: float, y: float, half: float, z: float, support: str) -> Region:
    return Region((x - half, y - half), (x + half, y + half), z, support)
