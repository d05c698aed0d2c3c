"""The Packing stream map: the functions stream.pddl names, on :mod:`coast_z3.sim`.

Every failure here is geometric or physical. The placement streams put the items where the
plan's state says (the fluents) and ask the geometry: a floor or stack pose must be clear of
everything (:func:`~coast_z3.sim.samplers.packed_placements` tries the poses a person would,
flush along the box's row) and must stay put when physics runs for a moment
(:func:`~coast_z3.sim.stability.check_stability`); the lid's pose on the rim must be clear of
what sticks out above the walls and must not tip. IK and the motions are Shelf's, with the
hand coming from above. No stream reads an item's kind or any other symbolic fact.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ...sim import fixtures
from ...sim.geometry import Pose, multiply
from ...sim.samplers import Grasp, Region, is_clear, packed_placements, top_grasps
from ...sim.stability import check_stability
from ...sim.streams import Conf, MotionStreams, Trajectory
from ...sim.world import World
from ...streams.generator import from_gen_fn
from . import HOME, PackingScene

DOWN = (0.0, 0.0, -1.0)  # the hand comes from above
#: how far under the top face the tool point holds a body: the Panda's fingertips reach
#: 1.1 cm below the tool point, so a slab (2.5 cm) is held 4 mm under its top (fingertips
#: 1 cm above what it lies on), a block 2 cm under its top, the lid's knob 1.5 cm
BELOW_TOP = {"slab": 0.004, "block": 0.02, "knob": 0.015}
IK_ATTEMPTS = 2
HALF_TURN = Pose((0.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0))  # about the tool's z axis
GAP = 0.006  # between neighbours in a row: more than the 5 mm the carried check keeps
LID_LIFT = 0.002


@dataclass
class PackingStreams:
    """The streams of one Packing problem over its own world (kept for the problem's life)."""

    world: World
    scene: PackingScene
    rng: np.random.Generator

    def __post_init__(self) -> None:
        self.motion = MotionStreams(self.world, self.rng, allowed_approaches=[DOWN],
                                    yaws=(0.0,), ik_seed=HOME, ik_attempts=IK_ATTEMPTS)
        self.home = Conf(self.motion.robot, tuple(HOME))
        self.items = tuple(self.scene.items)

    # ------------------------------------------------------------------ samplers
    def sample_grasp(self, body: str) -> Iterator[tuple[Grasp]]:
        """The top grasp of ``body``, fingers across its 6 cm width (x in its frame); of the
        two (wrist half a turn apart, the same hold on a box) the one nearest home's hand
        orientation: inverse kinematics tries the other too."""
        if body == self.scene.lid:
            grasps = top_grasps(self.world, body, part=fixtures.LID_KNOB,
                                below_top=BELOW_TOP["knob"], finger_axes=(0,))
        else:
            thin = self.world.body(body).size[2] < 0.03
            grasps = top_grasps(self.world, body, below_top=BELOW_TOP["slab" if thin else "block"],
                                finger_axes=(0,))
        robot = self.world.robot(self.motion.robot)
        home = robot.tool_matrix(self.home.values)[:3, :3]
        frame = self.world.pose(body).matrix()

        def turn(grasp: Grasp) -> float:
            return float(np.trace(home.T @ (frame @ grasp.tool_in_body.matrix())[:3, :3]))

        yield (max(grasps, key=turn),)

    def _inside(self) -> list[str]:
        """The items whose centre is over the box's floor now (the ones a placement could
        knock over)."""
        region = fixtures.inside(self.world, self.scene.box)
        out = []
        for name in self.items:
            x, y, _ = self.world.pose(name).position
            if region.low[0] <= x <= region.high[0] and region.low[1] <= y <= region.high[1]:
                out.append(name)
        return out

    def _placements(self, body: str, region: Region, centre: float | None, fluents,
                    end_gap: float | None = None) -> Iterator[tuple[Pose] | None]:
        """Clear poses of ``body`` on ``region`` (flush-first, along the box's row) that stay
        put in a short physics check with the items inside free to move."""
        poses = packed_placements(self.world, body, region, self.rng, axis=1, centre=centre,
                                  gap=GAP, end_gap=end_gap)
        while True:
            found = None
            with self.world.preserved():
                self.motion._apply(fluents)
                while True:
                    pose = next(poses)
                    if pose is None:
                        break
                    free = [body, *(n for n in self._inside() if n != body)]
                    if check_stability(self.world, free, poses=[(body, pose)]).stable:
                        found = pose
                        break
            yield None if found is None else (found,)

    def sample_floor(self, body: str, fluents=()) -> Iterator[tuple[Pose] | None]:
        """Poses of ``body`` on the box's floor, clear of the items the state puts there."""
        with self.world.preserved():
            region = fixtures.inside(self.world, self.scene.box)
        yield from self._placements(body, region, None, fluents)

    def sample_stack(self, body: str, below: str, fluents=()) -> Iterator[tuple[Pose] | None]:
        """Poses of ``body`` resting on ``below`` where the state puts it (on its top face,
        centred on it first), clear of the others and stable with everything inside free.
        When the state puts ``below`` nowhere (it is held) there is nothing to rest on."""
        below_pose = next((f[2] for f in fluents or ()
                           if str(f[0]).lower() == "atpose" and f[1] == below), None)
        if body == below or below_pose is None:
            return
        with self.world.preserved():
            self.world.set_pose(below, below_pose)
            region = Region.top_of(self.world, below)
        # the top's ends are no walls: a row on a slab may reach to them (the box's walls are
        # 1 cm further out)
        yield from self._placements(body, region, below_pose.position[1], fluents, end_gap=0.0)

    def sample_lid(self, lid: str, fluents=()) -> Iterator[tuple[Pose] | None]:
        """The lid's pose closing the box, when it is clear of what the state puts inside
        (nothing may reach up to the lid's plate) and rests there in a short physics check."""
        while True:
            found = None
            with self.world.preserved():
                self.motion._apply(fluents)
                pose = fixtures.closing_pose(self.world, lid, self.scene.box, lift=LID_LIFT)
                self.world.set_pose(lid, pose)
                if is_clear(self.world, lid, LID_LIFT, support=self.scene.box) and \
                        check_stability(self.world, [lid, *self._inside()]).stable:
                    found = pose.rounded(5)
            yield None if found is None else (found,)

    # ------------------------------------------------------------------ kinematics, motions
    def inverse_kinematics(self, body: str, grasp: Grasp, pose: Pose, fluents=()
                           ) -> Iterator[tuple[Conf, Trajectory] | None]:
        """The pre-grasp configuration above ``body`` and the straight-down approach, for
        ``grasp`` or its half turn about the approach axis."""
        turned = replace(grasp, tool_in_body=multiply(grasp.tool_in_body, HALF_TURN))
        first = self.motion.inverse_kinematics(body, pose, grasp, fluents=fluents)
        second = self.motion.inverse_kinematics(body, pose, turned, fluents=fluents)
        while True:
            found = next(first)
            yield found if found is not None else next(second)

    def plan_free_motion(self, body: str, pose: Pose, grasp: Grasp, q: Conf,
                         approach: Trajectory, fluents=()) -> Iterator[tuple[Trajectory] | None]:
        """Home to ``q`` with the hand empty and ``body`` at ``pose``."""
        del grasp, approach
        yield from self.motion.plan_free_motion(self.home, q,
                                                fluents=_with(fluents, body, pose))

    def plan_holding_motion(self, body: str, pose: Pose, grasp: Grasp, q: Conf,
                            approach: Trajectory, fluents=()
                            ) -> Iterator[tuple[Trajectory] | None]:
        """Home to ``q`` holding ``body`` with ``grasp``."""
        del pose, approach
        yield from self.motion.plan_holding_motion(self.home, q, body, grasp,
                                                   fluents=_without(fluents, body))

    def stream_map(self) -> dict:
        return {"sample-grasp": from_gen_fn(self.sample_grasp),
                "sample-floor": from_gen_fn(self.sample_floor),
                "sample-stack": from_gen_fn(self.sample_stack),
                "sample-lid": from_gen_fn(self.sample_lid),
                "inverse-kinematics": from_gen_fn(self.inverse_kinematics),
                "plan-free-motion": from_gen_fn(self.plan_free_motion),
                "plan-holding-motion": from_gen_fn(self.plan_holding_motion)}


def _with(fluents: Sequence, body: str, pose: Pose) -> list:
    return _without(fluents, body) + [("atpose", body, pose)]


def _without(fluents: Sequence, body: str) -> list:
    return [f for f in fluents or () if not (str(f[0]).lower() == "atpose" and f[1] == body)]
