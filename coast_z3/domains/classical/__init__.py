"""Classical planning domains with seeded problem generators.

These exercise the PDDL front end and every task-planner backend; they are written for this
package (blocksworld, gripper, logistics, briefcase with conditional effects and derived
predicates, warehouse with quantified and disjunctive preconditions). Each generator returns
the problem as PDDL text and takes an explicit seed, so a benchmark set is reproducible.
"""

from __future__ import annotations

import random
from importlib import resources

from ...errors import OptionError

DOMAINS = ("blocksworld", "gripper", "logistics", "briefcase", "warehouse", "shelf")

#: The Shelf corridor constraint of the paper's Shelf domain, for the symbolic shelf domain.
SHELF_CORRIDOR = '''"""Reach in from the front: a tile is blocked while a block stands in front."""
VERSION = 1


def constraints(c):
    c.forbid(c.action("pick", b="?b", t="?t"),
             when=c.exists("?o ?f", c.fact("in-front", "?f", "?t") & c.fact("on", "?o", "?f")),
             reason="the approach to ?t is blocked", id="corridor-pick")
    c.forbid(c.action("place", b="?b", t="?t"),
             when=c.exists("?o ?f", c.fact("in-front", "?f", "?t") & c.fact("on", "?o", "?f")),
             reason="the approach to ?t is blocked", id="corridor-place")
'''


def domain_text(name: str) -> str:
    """The PDDL text of a bundled classical domain."""
    if name not in DOMAINS:
        raise KeyError(f"unknown classical domain {name!r}; known: {', '.join(DOMAINS)}")
    return (resources.files(__package__) / "pddl" / f"{name}.pddl").read_text("utf-8")


def domain_path(name: str) -> str:
    """A filesystem path to the bundled domain file (for the command line and Fast Downward)."""
    domain_text(name)  # validates the name
    return str(resources.files(__package__) / "pddl" / f"{name}.pddl")


def _rng(seed: int | random.Random) -> random.Random:
    return seed if isinstance(seed, random.Random) else random.Random(seed)


def _towers(blocks: list[str], rng: random.Random) -> list[list[str]]:
    order = list(blocks)
    rng.shuffle(order)
    towers: list[list[str]] = []
    for block in order:
        if towers and rng.random() < 0.6:
            rng.choice(towers).append(block)
        else:
            towers.append([block])
    return towers


def _tower_atoms(towers: list[list[str]]) -> list[str]:
    atoms = []
    for tower in towers:
        atoms.append(f"(ontable {tower[0]})")
        atoms.extend(f"(on {upper} {lower})" for lower, upper in zip(tower, tower[1:]))
        atoms.append(f"(clear {tower[-1]})")
    return atoms


def blocksworld(n: int, seed: int | random.Random = 0) -> str:
    """Random initial and goal towers of ``n`` blocks."""
    rng = _rng(seed)
    blocks = [f"b{i}" for i in range(1, n + 1)]
    init = _tower_atoms(_towers(blocks, rng)) + ["(handempty)"] + [f"(block {b})" for b in blocks]
    goal = [a for a in _tower_atoms(_towers(blocks, rng)) if a.startswith("(on ")]
    if not goal:
        goal = ["(on b2 b1)"] if n >= 2 else ["(holding b1)"]
    return _problem(f"blocks-{n}", "blocksworld", " ".join(blocks), init, goal)


def gripper(balls: int, seed: int | random.Random = 0) -> str:
    """All balls start in room a and must go to room b (the seed picks nothing; kept uniform)."""
    del seed
    names = [f"ball{i}" for i in range(1, balls + 1)]
    objects = f"rooma roomb - room left right - gripper {' '.join(names)} - ball"
    init = ["(at-robby rooma)", "(free left)", "(free right)"] + [f"(at {b} rooma)" for b in names]
    goal = [f"(at {b} roomb)" for b in names]
    return _problem(f"gripper-{balls}", "gripper", objects, init, goal)


def logistics(cities: int, packages: int, trucks_per_city: int = 1, airplanes: int = 1,
              locations_per_city: int = 2, seed: int | random.Random = 0) -> str:
    """Packages at random locations, each to be delivered to another random location."""
    rng = _rng(seed)
    objects, init = [], []
    locations: list[str] = []
    airports: list[str] = []
    for c in range(1, cities + 1):
        city = f"city{c}"
        objects.append(f"{city} - city")
        airport = f"apt{c}"
        airports.append(airport)
        objects.append(f"{airport} - airport")
        init.append(f"(in-city {airport} {city})")
        in_city = [airport]
        for loc in range(1, locations_per_city):
            name = f"loc{c}-{loc}"
            objects.append(f"{name} - location")
            init.append(f"(in-city {name} {city})")
            in_city.append(name)
        locations.extend(in_city)
        for t in range(1, trucks_per_city + 1):
            truck = f"truck{c}-{t}"
            objects.append(f"{truck} - truck")
            init.append(f"(at {truck} {rng.choice(in_city)})")
    for a in range(1, airplanes + 1):
        objects.append(f"plane{a} - airplane")
        init.append(f"(at plane{a} {rng.choice(airports)})")
    goal = []
    for p in range(1, packages + 1):
        objects.append(f"pkg{p} - package")
        start, end = rng.sample(locations, 2)
        init.append(f"(at pkg{p} {start})")
        goal.append(f"(at pkg{p} {end})")
    return _problem(f"logistics-{cities}-{packages}", "logistics", " ".join(objects), init, goal)


def briefcase(locations: int, items: int, seed: int | random.Random = 0) -> str:
    """A ring of one-way roads with random lengths; items start and end at random locations."""
    rng = _rng(seed)
    locs = [f"l{i}" for i in range(1, locations + 1)]
    names = [f"item{i}" for i in range(1, items + 1)]
    init = [f"(case-at {locs[0]})", "(= (total-cost) 0)"]
    for a, b in zip(locs, locs[1:] + locs[:1]):
        if a != b:
            init.append(f"(road {a} {b})")
            init.append(f"(= (length {a} {b}) {rng.randint(1, 9)})")
    for item in names:
        start, end = (rng.sample(locs, 2) if len(locs) > 1 else (locs[0], locs[0]))
        init.append(f"(at {item} {start})")
        init.append(f"(wants {item} {end})")
    objects = f"{' '.join(locs)} - location {' '.join(names)} - item"
    return _problem(f"briefcase-{locations}-{items}", "briefcase", objects, init, ["(done)"],
                    metric=True)


def warehouse(zones: int, crates: int, robots: int = 2, seed: int | random.Random = 0) -> str:
    """Zones in a corridor; every crate is assigned to a zone and every zone must be sealed."""
    rng = _rng(seed)
    zone_names = [f"z{i}" for i in range(1, zones + 1)]
    robot_names = [f"r{i}" for i in range(1, robots + 1)]
    crate_names = [f"c{i}" for i in range(1, crates + 1)]
    init = []
    for a, b in zip(zone_names, zone_names[1:]):
        init += [f"(adjacent {a} {b})", f"(adjacent {b} {a})"]
    for i, robot in enumerate(robot_names):
        init += [f"(robot-at {robot} {zone_names[i % zones]})", f"(free {robot})"]
    init.append(f"(strong {robot_names[0]})")
    for crate in crate_names:
        init.append(f"(crate-at {crate} {rng.choice(zone_names)})")
        init.append(f"(assigned {crate} {rng.choice(zone_names)})")
        if rng.random() < 0.3:
            init.append(f"(heavy {crate})")
    objects = (f"{' '.join(robot_names)} - robot {' '.join(crate_names)} - crate "
               f"{' '.join(zone_names)} - zone")
    goal = [f"(sealed {z})" for z in zone_names]
    return _problem(f"warehouse-{zones}-{crates}", "warehouse", objects, init, goal)


def shelf(blocks: int, seed: int | random.Random = 0, rows: int = 3, columns: int = 4,
          boxed: bool = True) -> str:
    """Symbolic Shelf: ``blocks`` blocks on a rows x columns grid (row 1 is the open front);
    the red block starts at the back of a column with other blocks in front of it, and the
    goal is the red block on the middle tile of the second row.

    ``boxed=False`` keeps the tiles in front of the red block and of the goal tile free, so
    the corridor constraint does not change the shortest plan (to measure its overhead)."""
    capacity = rows * columns - 1 - (0 if boxed else rows)
    if not 1 <= blocks <= capacity:
        raise OptionError(f"between 1 and {capacity} blocks fit on this shelf")
    rng = _rng(seed)
    tiles = [f"t{r}{c}" for r in range(1, rows + 1) for c in range(1, columns + 1)]
    goal_tile = f"t2{(columns + 1) // 2}"
    red_column = rng.choice([c for c in range(1, columns + 1)])
    red_tile = f"t{rows}{red_column}"
    if red_tile == goal_tile:
        red_tile = f"t{rows}{red_column % columns + 1}"
    column = int(red_tile[2:])
    front = [f"t{r}{column}" for r in range(1, rows)]
    goal_front = [f"t{r}{goal_tile[2:]}" for r in range(1, int(goal_tile[1]))]
    keep_free = set() if boxed else set(front) | set(goal_front)
    others = [t for t in tiles
              if t not in front and t not in (red_tile, goal_tile) and t not in keep_free]
    rng.shuffle(others)
    names = ["red"] + [f"b{i}" for i in range(1, blocks)]
    placed = {"red": red_tile}
    spots = (front if boxed else []) + others
    for name, tile in zip(names[1:], spots):
        placed[name] = tile
    init = [f"(on {b} {t})" for b, t in placed.items()] + ["(handempty)", "(red red)"]
    init += [f"(free {t})" for t in tiles if t not in placed.values()]
    init += [f"(in-front t{r}{c} t{s}{c})" for c in range(1, columns + 1)
             for s in range(1, rows + 1) for r in range(1, s)]
    objects = f"{' '.join(names)} - block {' '.join(tiles)} - tile"
    name = f"shelf-{blocks}" if boxed else f"shelf-open-{blocks}"
    return _problem(name, "shelf", objects, init, [f"(on red {goal_tile})"])


def shelf_long(blocks: int, seed: int | random.Random = 0, rows: int = 3,
               columns: int = 4) -> str:
    """Symbolic Shelf whose plans are long under the corridor constraint: the red block at the
    back of one column, the goal the back tile of another, every tile in front of both
    occupied, the other blocks on random tiles. With 8-9 blocks on the 4x3 shelf only 3-4
    tiles are free, so the blockers must be shuffled through them: plans of 14-34 steps
    (``SHELF_LONG_TASKS``). Why a generator of its own: :func:`shelf` leaves the goal's
    column open, which keeps its plans at 6-12 steps.

    Without the corridor constraint the shortest plan is still 2 steps (pick and place the
    red block). With ``rows * columns - 2`` blocks or more the task is unsolvable under the
    corridor rule (no tile left to move a blocker to)."""
    capacity = rows * columns - 1
    minimum = 2 * (rows - 1) + 1
    if rows < 2 or columns < 2:
        raise OptionError("the long shelf needs at least 2 rows and 2 columns")
    if not minimum <= blocks <= capacity:
        raise OptionError(f"between {minimum} and {capacity} blocks fit this shelf's layout")
    rng = _rng(seed)
    tiles = [f"t{r}{c}" for r in range(1, rows + 1) for c in range(1, columns + 1)]
    red_column, goal_column = rng.sample(range(1, columns + 1), 2)
    red_tile, goal_tile = f"t{rows}{red_column}", f"t{rows}{goal_column}"
    blocked = ([f"t{r}{red_column}" for r in range(1, rows)]
               + [f"t{r}{goal_column}" for r in range(1, rows)])
    others = [t for t in tiles if t not in blocked and t not in (red_tile, goal_tile)]
    rng.shuffle(others)
    names = ["red"] + [f"b{i}" for i in range(1, blocks)]
    placed = {"red": red_tile}
    placed.update(zip(names[1:], blocked + others))
    init = [f"(on {b} {t})" for b, t in placed.items()] + ["(handempty)", "(red red)"]
    init += [f"(free {t})" for t in tiles if t not in placed.values()]
    init += [f"(in-front t{r}{c} t{s}{c})" for c in range(1, columns + 1)
             for s in range(1, rows + 1) for r in range(1, s)]
    objects = f"{' '.join(names)} - block {' '.join(tiles)} - tile"
    seed_name = seed if isinstance(seed, int) else "rng"
    return _problem(f"shelf-long-{blocks}-{seed_name}", "shelf", objects, init,
                    [f"(on red {goal_tile})"])


#: (blocks, seed) of the long-horizon benchmark tasks, 8 and 9 blocks: shortest plans found
#: under the corridor rule of 14 (8-0: chosen on a first probe's 16-step plans, later runs
#: find 14), 16 (8-1, 8-4; fd's) and 18 (9-x; fd's) steps; 8 blocks, seeds 2 and 3: 12 and 14 steps;
#: 7 blocks: 10-14 steps; 10 blocks: unsolvable.
SHELF_LONG_TASKS = ((8, 0), (8, 1), (8, 4), (9, 0), (9, 1), (9, 2))


def _problem(name: str, domain: str, objects: str, init: list[str], goal: list[str],
             metric: bool = False) -> str:
    lines = [f"(define (problem {name})", f"  (:domain {domain})",
             f"  (:objects {objects})", "  (:init"]
    lines += [f"    {atom}" for atom in init]
    lines.append("  )")
    lines.append("  (:goal (and " + " ".join(goal) + "))")
    if metric:
        lines.append("  (:metric minimize (total-cost))")
    lines.append(")")
    return "\n".join(lines) + "\n"


#: the size argument each generator takes first, and a small default for ``write_example``
EXAMPLE_SIZES = {"blocksworld": ("blocks", 4), "gripper": ("balls", 4),
                 "logistics": ("cities", 2), "briefcase": ("locations", 3),
                 "warehouse": ("zones", 3), "shelf": ("blocks", 6)}


def write_example(name: str, folder, size: int | None = None, seed: int = 0) -> list:
    """Write ``domain.pddl`` and ``problem.pddl`` of a classical domain into ``folder`` (and,
    for ``shelf``, its corridor constraints as ``shelf_rules.py``): the files the README's
    ``plan``, ``validate`` and constraint examples use. Returns the paths written."""
    from pathlib import Path

    if name not in DOMAINS:
        raise KeyError(f"unknown classical domain {name!r}; known: {', '.join(DOMAINS)}")
    size = EXAMPLE_SIZES[name][1] if size is None else size
    generators = {"blocksworld": blocksworld, "gripper": gripper,
                  "logistics": lambda n, s: logistics(n, 2, seed=s),
                  "briefcase": lambda n, s: briefcase(n, 2, s),
                  "warehouse": lambda n, s: warehouse(n, 3, seed=s), "shelf": shelf}
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "domain.pddl", out / "problem.pddl"]
    written[0].write_text(domain_text(name), encoding="utf-8")
    written[1].write_text(generators[name](size, seed), encoding="utf-8")
    if name == "shelf":
        written.append(out / "shelf_rules.py")
        written[-1].write_text(SHELF_CORRIDOR, encoding="utf-8")
    return written
