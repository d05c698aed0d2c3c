"""Motion benchmark: IK, collision checking and RRT-Connect in the shelf scene.

    python benchmarks/motion.py [--quick] [--json] [--out FILE.jsonl] [--seed N]

A fixed, seeded set of queries in ``coast_z3.sim.scenes.shelf_scene`` (8 blocks):
- IK: random reachable targets (the tool pose of random collision-free configurations),
  solved by the batched IK and checked for collision: success rate and time;
- collision checks: the time of one single-arm configuration check on free configurations;
- RRT-Connect (with shortcutting and the final fine re-check) from the ready configuration to
  the pre-grasp of every block that has one (5 seeded scenes, 3 repeats; ``--quick``: one
  scene, once), empty-handed and then holding a block: success and time; every returned
  path re-checked independently at 0.005 rad;
- the same RRT queries through OMPL's RRTConnect (``ompl`` wheel, optional) with the same
  collision checker and OMPL's path simplification, as the reference in the same run.
Rows are appended to the JSONL file as they are measured; a rerun with the same ``--out``
keeps them and measures only what is missing. ``--json`` prints one object (the summary).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from coast_z3.jsonl import open_for_append

RECHECK = 0.005  # radians: finer than the planner's own final check (0.01)


def _load(path: Path) -> list[dict]:
    """The rows already written (a line cut by an interruption is measured again)."""
    from coast_z3.jsonl import read_jsonl

    return read_jsonl(path, missing_ok=True)


def scene(seed: int):
    from coast_z3.sim.collision import CollisionChecker
    from coast_z3.sim.scenes import shelf_scene

    world, layout = shelf_scene(8, seed=seed, boxed=False)
    robot = world.robot("panda")
    return world, layout, robot, CollisionChecker(world, robot)


def ik_queries(robot, checker, count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    targets = []
    while len(targets) < count:
        q = rng.uniform(robot.lower, robot.upper)
        if checker(q):
            targets.append(robot.tool_matrix(q))
    return targets


def rrt_queries(world, robot, checker, seed: int) -> list[tuple[str, np.ndarray]]:
    """(block, goal) pairs: a collision-free pre-grasp configuration of each block."""
    from coast_z3.sim.samplers import box_grasps

    rng = np.random.default_rng(seed + 1)
    queries = []
    for block in world.movable():
        pose = world.pose(block)
        for grasp in box_grasps(world, block, allowed=[(1.0, 0.0, 0.0)]):
            goal = robot.ik_free(grasp.pregrasp_pose(pose), checker, rng)
            if goal is not None:
                queries.append((block, goal))
                break
    return queries


def measure_ik(robot, checker, target, rng) -> dict:
    start = time.perf_counter()
    q = robot.ik_free(target, checker, rng, attempts=1)
    return {"kind": "ik", "solved": q is not None, "ms": (time.perf_counter() - start) * 1e3}


def measure_checks(robot, checker, count: int, seed: int) -> dict:
    rng = np.random.default_rng(seed + 2)
    free = []
    while len(free) < count:
        q = rng.uniform(robot.lower, robot.upper)
        if checker(q):
            free.append(q)
    times = []
    for q in free:
        start = time.perf_counter()
        checker(q)
        times.append(time.perf_counter() - start)
    return {"kind": "checks", "count": count, "median_us": statistics.median(times) * 1e6,
            "p90_us": float(np.percentile(times, 90)) * 1e6}


def _holding(world, robot, held: str | None):
    """A context where ``robot`` holds ``held`` at its tool (or nothing)."""
    from contextlib import contextmanager

    from coast_z3.sim.collision import CollisionChecker
    from coast_z3.sim.geometry import Pose

    @contextmanager
    def context():
        with world.preserved():
            if held is not None:
                tool = np.array(robot.tool_pose().position)
                world.set_pose(held, Pose(tuple(tool)))
                world.attach(held, robot.name)
            yield CollisionChecker(world, robot)

    return context()


def measure_rrt(world, robot, start, goal, rng, held, time_limit: float) -> dict:
    from coast_z3.sim.motion import path_is_free, rrt_connect

    with _holding(world, robot, held) as checker:
        if not (checker(start) and checker(goal)):
            return {"skipped": True}
        result = rrt_connect(checker, start, goal, robot.lower, robot.upper, rng,
                             time_limit=time_limit)
        ok = result.ok and path_is_free(checker, result.path, RECHECK)
    return {"solved": result.ok, "ms": result.time_s * 1e3, "recheck_ok": ok if result.ok
            else None, "waypoints": len(result.path) if result.ok else None}


def measure_ompl(world, robot, start, goal, held, time_limit: float, seed: int) -> dict:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    from coast_z3.sim.motion import path_is_free

    ou.RNG.setSeed(seed + 7)
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    dof = len(robot.lower)
    with _holding(world, robot, held) as checker:
        if not (checker(start) and checker(goal)):
            return {"skipped": True}
        space = ob.RealVectorStateSpace(dof)
        bounds = ob.RealVectorBounds(dof)
        for i in range(dof):
            bounds.setLow(i, float(robot.lower[i]))
            bounds.setHigh(i, float(robot.upper[i]))
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        setup.setStateValidityChecker(
            lambda state: checker(np.array([state[i] for i in range(dof)])))
        # the same edge resolution as ours: 0.05 rad of the joint-space extent
        setup.getSpaceInformation().setStateValidityCheckingResolution(
            0.05 / space.getMaximumExtent())
        a, b = space.allocState(), space.allocState()
        for i in range(dof):
            a[i], b[i] = float(start[i]), float(goal[i])
        setup.setStartAndGoalStates(a, b)
        setup.setPlanner(og.RRTConnect(setup.getSpaceInformation()))
        began = time.perf_counter()
        solved = bool(setup.solve(time_limit))
        path = None
        if solved and setup.haveExactSolutionPath():
            setup.simplifySolution(0.05)
            states = setup.getSolutionPath().getStates()
            path = np.array([[s[i] for i in range(dof)] for s in states])
        elapsed = (time.perf_counter() - began) * 1e3
        ok = path is not None and path_is_free(checker, path, RECHECK)
    return {"solved": path is not None, "ms": elapsed,
            "recheck_ok": ok if path is not None else None}


def _ompl_available() -> bool:
    try:
        import ompl.geometric  # noqa: F401
    except ImportError:
        return False
    return True


def run(out: Path, quick: bool, seed: int, log=print) -> list[dict]:
    rows = _load(out)
    done = {(r["kind"], r.get("index"), r.get("held")) for r in rows}
    world, _, robot, checker = scene(seed)
    try:
        def write(row: dict) -> None:
            rows.append(row)
            with open_for_append(out) as handle:  # a torn last row is cut first
                handle.write(json.dumps(row) + "\n")

        if ("checks", None, None) not in done:
            write(measure_checks(robot, checker, 300 if quick else 2000, seed))
        targets = ik_queries(robot, checker, 40 if quick else 300, seed)
        rng = np.random.default_rng(seed + 3)
        for index, target in enumerate(targets):
            if ("ik", index, None) not in done:
                write(dict(measure_ik(robot, checker, target, rng), index=index))
        from coast_z3.sim.robot import PANDA_READY

        ompl = _ompl_available()
        repeats = 1 if quick else 3
        for scene_seed in range(seed, seed + (1 if quick else 5)):
            if scene_seed != seed:
                world.close()
                world, _, robot, checker = scene(scene_seed)
            start = np.array(PANDA_READY)  # checks move the arm: name the start explicitly
            robot.set_configuration(start)
            queries = rrt_queries(world, robot, checker, scene_seed)
            held_block = "held-block"
            world.add_box(held_block, (0.04, 0.04, 0.04), (2.0, 2.0, 0.02), colour="orange")
            for held in (None, held_block):
                for number, (block, goal) in enumerate(queries * repeats):
                    index = f"{scene_seed}:{number}"
                    for kind in ("rrt",) + (("ompl",) if ompl else ()):
                        if (kind, index, held) in done:
                            continue
                        if kind == "rrt":
                            row = measure_rrt(world, robot, start, goal,
                                              np.random.default_rng([scene_seed, number]),
                                              held, 2.0)
                        else:
                            row = measure_ompl(world, robot, start, goal, held, 2.0,
                                               scene_seed * 100 + number)
                        write(dict(row, kind=kind, index=index, held=held, block=block))
            log(f"scene {scene_seed}: {len(queries)} pick queries x {repeats}, done")
    finally:
        world.close()
    return rows


def summarise(rows: list[dict]) -> dict:
    ik = [r for r in rows if r["kind"] == "ik"]
    checks = next((r for r in rows if r["kind"] == "checks"), {})

    def motion(kind: str, held) -> dict:
        chosen = [r for r in rows if r["kind"] == kind and r.get("held") == held
                  and not r.get("skipped")]
        solved = [r for r in chosen if r["solved"]]
        return {"queries": len(chosen),
                "success_rate": len(solved) / len(chosen) if chosen else None,
                "median_ms": statistics.median(r["ms"] for r in solved) if solved else None,
                "recheck_pass_rate": (sum(bool(r["recheck_ok"]) for r in solved) / len(solved)
                                      if solved else None)}

    ours = motion("rrt", None)
    held = motion("rrt", "held-block")
    ompl = motion("ompl", None)
    ompl_held = motion("ompl", "held-block")
    summary = {
        "ik_success_rate": sum(r["solved"] for r in ik) / len(ik) if ik else None,
        "ik_median_ms": statistics.median(r["ms"] for r in ik) if ik else None,
        "collision_check_median_us": checks.get("median_us"),
        "rrt_success_rate": ours["success_rate"], "rrt_median_ms": ours["median_ms"],
        "path_recheck_pass_rate": ours["recheck_pass_rate"],
        "rrt_holding": held, "ompl": ompl if ompl["queries"] else None,
        "ompl_holding": ompl_held if ompl_held["queries"] else None}
    if ompl["queries"] and ours["median_ms"] and ompl["median_ms"]:
        summary["rrt_over_ompl_median"] = ours["median_ms"] / ompl["median_ms"]
    return summary


def table(summary: dict) -> str:
    def fmt(value, digits=2):
        return "-" if value is None else f"{value:.{digits}f}"

    lines = ["| measure | ours | OMPL RRTConnect (same checker) |", "|---|---:|---:|",
             f"| IK success rate | {fmt(summary['ik_success_rate'], 3)} | |",
             f"| IK median ms | {fmt(summary['ik_median_ms'])} | |",
             f"| collision check median µs | {fmt(summary['collision_check_median_us'], 1)} | |"]
    ompl = summary.get("ompl") or {}
    ompl_held = summary.get("ompl_holding") or {}
    held = summary["rrt_holding"]
    lines += [f"| RRT success rate | {fmt(summary['rrt_success_rate'], 3)} | "
              f"{fmt(ompl.get('success_rate'), 3)} |",
              f"| RRT median ms (with shortcutting) | {fmt(summary['rrt_median_ms'], 1)} | "
              f"{fmt(ompl.get('median_ms'), 1)} |",
              f"| paths passing the 0.005 rad re-check | "
              f"{fmt(summary['path_recheck_pass_rate'], 3)} | "
              f"{fmt(ompl.get('recheck_pass_rate'), 3)} |",
              f"| holding: RRT success rate | {fmt(held['success_rate'], 3)} | "
              f"{fmt(ompl_held.get('success_rate'), 3)} |",
              f"| holding: RRT median ms | {fmt(held['median_ms'], 1)} | "
              f"{fmt(ompl_held.get('median_ms'), 1)} |",
              f"| holding: re-check pass rate | {fmt(held['recheck_pass_rate'], 3)} | "
              f"{fmt(ompl_held.get('recheck_pass_rate'), 3)} |"]
    if "rrt_over_ompl_median" in summary:
        lines.append(f"\nours / OMPL median planning time: {summary['rrt_over_ompl_median']:.2f}x")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer queries (CI-sized)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--out", default=None, help="rows as JSONL (resumable)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.out:
        out = Path(args.out)
    else:
        out = Path(tempfile.mkdtemp(prefix="coast-z3-motion-")) / "rows.jsonl"
    out.parent.mkdir(parents=True, exist_ok=True)
    log = (lambda *a: print(*a, file=sys.stderr)) if args.json else print
    rows = run(out, args.quick, args.seed, log)
    summary = summarise(rows)
    summary_path = out.with_suffix(".summary.json")
    summary_path.write_text(json.dumps(summary, indent=2), encoding="utf-8")
    if args.json:
        print(json.dumps(summary))
    else:
        print(table(summary))
        print(f"\nrows: {out}\nsummary: {summary_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
