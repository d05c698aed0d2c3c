"""Hostile-input sweep: generated attacks on every reader, counted by outcome.

    python benchmarks/hostile.py [--quick] [--seed N] [--cli K] [--out FILE.json] [--json]

Each class generates its cases from one seeded ``random.Random`` (nothing stored): mutated
PDDL files, goals nested up to 5000 deep, cost and name tokens, special and binary files
for the three file readers, constraints code nested past Python's parser, and mutated
sandbox replies. Every case ends in one of three ways: *accepted* (it was valid after all),
*safe failure* (one of our typed errors, naming the file), or *internal error* (anything
else: a bug). ``--cli K`` also runs K cases of each file class through the ``coast-z3``
command in a child process and counts anything but exit 2 with one line on stderr (bad
input) or exit 1 with a verdict on stdout (an empty plan is invalid), a traceback or a hang
(60 s) as an internal error. The table is what
docs/hostile.md quotes; the exit code is 1 when any internal error was seen.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import string
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from coast_z3.constraints.builder import MAX_CONDITION_DEPTH
from coast_z3.constraints.loader import constraints_from_source, load_constraints
from coast_z3.constraints.model import ConstraintSet
from coast_z3.constraints.policy import check_untrusted_source
from coast_z3.constraints.reply import check_reply, decode_reply
from coast_z3.domains import classical, toy
from coast_z3.errors import CoastZ3Error, PlanFormatError
from coast_z3.pddl import ground, load_domain, parse_domain, parse_problem, read_plan
from coast_z3.streams.problem import load
from coast_z3.textfile import read_text_file

ROOT = Path(__file__).resolve().parents[1]
Case = Callable[[], object]  # runs one case; returns on acceptance, raises otherwise

SOURCES = [(classical.domain_text(name), problem) for name, problem in (
    ("briefcase", classical.briefcase(3, 2, 0)), ("warehouse", classical.warehouse(2, 2, seed=0)),
    ("logistics", classical.logistics(2, 2, seed=0)), ("gripper", classical.gripper(2, 0)))]
TOKEN = re.compile(r"\(|\)|[^\s()]+")
POOL = ["(", ")", "-", "?x", ":action", ":parameters", "and", "or", "not", "either", "forall",
        "exists", "when", "=", "(=", "increase", "1e999", "nan", ".5", "-5", "1_000", "é",
        "\x00", "\ud800", ";", ":derived", "(and)", ":types", ":fluents", "9" * 32]
CHARACTERS = string.ascii_letters + string.digits + "-_.+#@?:;é\u0661\uff4f\u200b\x00 "


# ----------------------------------------------------------------------------- generators


def _mutate(text: str, rng: random.Random) -> str:
    # comments go first: joined onto one line, a header comment swallowed the whole file
    tokens = TOKEN.findall(re.sub(r";[^\n]*", "", text))
    kind = rng.choice(["truncate", "swap", "delete", "insert", "duplicate", "nest"])
    if kind == "truncate":
        return text[:rng.randrange(len(text) + 1)]
    i = rng.randrange(len(tokens))
    if kind == "swap":
        j = rng.randrange(len(tokens))
        tokens[i], tokens[j] = tokens[j], tokens[i]
    elif kind == "delete":
        del tokens[i]
    elif kind == "insert":
        tokens.insert(i, rng.choice(POOL))
    elif kind == "duplicate":
        tokens.insert(i, tokens[i])
    else:
        depth = rng.choice([10, 130, 1000, 20000])
        tokens[i:i + 1] = ["(and"] * depth + [tokens[i]] + [")"] * depth
    return " ".join(tokens)


def pddl_mutations(rng: random.Random, n: int) -> Iterator[Case]:
    for _ in range(n):
        domain_text, problem_text = rng.choice(SOURCES)
        if rng.random() < 0.5:
            domain_text = _mutate(domain_text, rng)
        else:
            problem_text = _mutate(problem_text, rng)

        def case(d=domain_text, p=problem_text):
            domain = parse_domain(d, "fuzz-domain.pddl")
            return ground(domain, parse_problem(p, domain, "fuzz-problem.pddl"))
        yield case


DEPTH_DOMAIN = """(define (domain d) (:requirements :adl) (:predicates (p ?x) (q))
 (:action a :parameters (?x) :precondition (p ?x) :effect (q)))"""


def pddl_depth(rng: random.Random, n: int) -> Iterator[Case]:
    domain = parse_domain(DEPTH_DOMAIN, "d.pddl")
    for _ in range(n):
        depth = rng.choice([1, 10, 60, 120, 126, 127, 200, 340, 1000, 5000])
        ops = [rng.choice(["and", "or", "not", "imply", "exists", "forall"])
               for _ in range(depth)]
        openers = {"and": "(and ", "or": "(or (q) ", "not": "(not ", "imply": "(imply (q) ",
                   "exists": "(exists (?v) ", "forall": "(forall (?v) "}
        goal = "".join(openers[op] for op in ops) + "(p o)" + ")" * depth
        text = f"(define (problem x) (:domain d) (:objects o) (:init (p o)) (:goal {goal}))"
        yield lambda t=text: ground(domain, parse_problem(t, domain, "p.pddl"))


COST_DOMAIN = """(define (domain d) (:requirements :action-costs) (:predicates (p ?x))
 (:functions (total-cost) - number)
 (:action a :parameters (?x) :precondition (and)
  :effect (and (p ?x) (increase (total-cost) {cost}))))"""


def _token(rng: random.Random) -> str:
    if rng.random() < 0.5:
        return "".join(rng.choice(CHARACTERS) for _ in range(rng.randint(1, 10)))
    return rng.choice(["-", ""]) + "".join(rng.choice("0123456789") for _ in range(
        rng.randint(0, 35))) + rng.choice(["", ".", ".5", "e-400", "e3", "_000"])


def pddl_tokens(rng: random.Random, n: int) -> Iterator[Case]:
    base = parse_domain(COST_DOMAIN.format(cost=1), "d.pddl")
    for i in range(n):
        token = _token(rng)
        if i % 2:
            yield lambda t=token: parse_domain(COST_DOMAIN.format(cost=t), "d.pddl")
        else:
            text = f"(define (problem x) (:domain d) (:objects {token}) (:goal (and)))"
            yield lambda t=text: parse_problem(t, base, "p.pddl")


def _file_contents(rng: random.Random, folder: Path, i: int) -> str:
    path = folder / f"case{i}"
    kind = rng.choice(["binary", "invalid-utf8", "sparse-huge", "fifo", "directory",
                       "device", "empty", "bom", "nul"])
    if kind == "binary":
        path.write_bytes(b"\x89PNG\r\n\x1a\n" + rng.randbytes(rng.randint(1, 5000)))
    elif kind == "invalid-utf8":
        text = rng.choice(SOURCES)[0].encode()
        cut = rng.randrange(len(text))
        path.write_bytes(text[:cut] + bytes([rng.randint(0x80, 0xff)]) + text[cut:])
    elif kind == "sparse-huge":
        with open(path, "wb") as handle:
            handle.truncate(rng.choice([40_000_000, 300_000_000]))
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "directory":
        path.mkdir()
    elif kind == "device":
        return "/dev/zero"
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "bom":
        path.write_bytes(b"\xef\xbb\xbf" + rng.choice(SOURCES)[0].encode())
    else:
        path.write_bytes(b"(define\x00 (domain d))")
    return str(path)


def files(rng: random.Random, n: int, folder: Path) -> Iterator[Case]:
    domain = load(toy.benchmark_problem(0)).domain
    for i in range(n):
        path = _file_contents(rng, folder, i)
        reader = i % 3
        if reader == 0:
            yield lambda p=path: load_domain(p)
        elif reader == 1:
            yield lambda p=path: read_plan(read_text_file(p, max_bytes=16_000_000,
                                                          error=PlanFormatError), p)
        else:
            yield lambda p=path: load_constraints(p, domain, trusted=False)


def _source(rng: random.Random) -> str:
    n = rng.choice([10, 100, 1000, 100_000])
    chain = rng.choice([MAX_CONDITION_DEPTH - 1, MAX_CONDITION_DEPTH, 985])
    reason = rng.choice([5, None, 2.5, "ok"])
    body = rng.choice([
        "    x = " + "+".join(["1"] * n),
        "    x = " + "-" * (n + 50_000) + "1",
        "    x = " + "(" * n + "1" + ")" * n,
        "    x = " + "[" * min(n, 2000) + "]" * min(n, 2000),
        "    x = " + "~" * min(n, 2000) + "c.fact('holding', 'red')",
        f"    x = c.fact('holding', 'red')\n    for i in range({chain}):\n        x = ~x\n"
        "    c.never(x)",
        f"    r = 'r'\n    for i in range({n}):\n        r = [r]\n"
        "    c.never(c.fact('holding', 'red'), reason=r)",
        f"    c.never(c.fact('holding', 'red'), reason={reason!r})",
    ])
    return "def constraints(c):\n" + body + "\n"


def constraint_sources(rng: random.Random, n: int) -> Iterator[Case]:
    domain = load(toy.benchmark_problem(0)).domain
    for i in range(n):
        source = _source(rng)
        if i % 2:
            yield lambda s=source: check_untrusted_source(s, "hostile.py")
        else:
            yield lambda s=source: constraints_from_source(s, domain, filename="hostile.py")


def _corrupt(value, rng: random.Random, depth: int = 0):
    if isinstance(value, dict) and value and rng.random() < 0.7:
        key = rng.choice(sorted(value))
        out = dict(value)
        roll = rng.random()
        if roll < 0.25:
            del out[key]
        elif roll < 0.5:
            out[key] = rng.choice([None, 5, True, "x", [], {}, [[["deep"]]], -1, 2.5])
        elif roll < 0.6:
            out["extra"] = 1
        else:
            out[key] = _corrupt(value[key], rng, depth + 1)
        return out
    if isinstance(value, list) and value and rng.random() < 0.7:
        i = rng.randrange(len(value))
        return value[:i] + [_corrupt(value[i], rng, depth + 1)] + value[i + 1:]
    return rng.choice([value, None, 0, "", [], {}])


def sandbox_replies(rng: random.Random, n: int) -> Iterator[Case]:
    domain = load(toy.benchmark_problem(0)).domain
    valid = {"ok": True, "constraints": constraints_from_source(
        toy.REFERENCE_CONSTRAINTS, domain, filename="ref.py").to_dict()}
    for i in range(n):
        if i % 5 == 0:
            depth = rng.choice([100, 145, 985, 100_000])
            data = b"[" * depth + b"]" * depth
        else:
            data = json.dumps(_corrupt(valid, rng)).encode()

        def case(d=data):
            reply = decode_reply(d, "hostile.py")
            check_reply(reply, "hostile.py")
            if reply["ok"]:
                return ConstraintSet.from_dict(reply["constraints"])
            return reply
        yield case


# ----------------------------------------------------------------------------- running


def run_class(cases: Iterator[Case]) -> dict:
    counts = {"tried": 0, "accepted": 0, "safe_failures": 0, "internal_errors": 0}
    examples: list[str] = []
    start = time.perf_counter()
    for case in cases:
        counts["tried"] += 1
        try:
            case()
        except CoastZ3Error:
            counts["safe_failures"] += 1
        except Exception as exc:  # the point: anything else is a bug, counted and shown
            counts["internal_errors"] += 1
            if len(examples) < 3:
                examples.append(f"{type(exc).__name__}: {str(exc)[:120]}")
        else:
            counts["accepted"] += 1
    counts["time_s"] = round(time.perf_counter() - start, 2)
    counts["examples"] = examples
    return counts


def cli_cases(rng: random.Random, k: int, folder: Path) -> dict:
    """K hostile files through ``coast-z3 plan``, ``validate`` and ``constraints check``."""
    counts = {"tried": 0, "accepted": 0, "safe_failures": 0, "internal_errors": 0}
    examples: list[str] = []
    domain = classical.domain_path("gripper")
    problem = folder / "gripper.pddl"
    problem.write_text(classical.gripper(2, 0), encoding="utf-8")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    start = time.perf_counter()
    for i in range(k):
        path = _file_contents(rng, folder, 10_000 + i)
        command = [["plan", path, str(problem)], ["validate", str(domain), str(problem), path],
                   ["constraints", "check", path]][i % 3]
        counts["tried"] += 1
        try:
            result = subprocess.run([sys.executable, "-m", "coast_z3", *command], env=env,
                                    capture_output=True, text=True, timeout=60)
        except subprocess.TimeoutExpired:
            counts["internal_errors"] += 1
            examples.append(f"hang: {' '.join(command)}")
            continue
        lines = result.stderr.strip().splitlines()
        if result.returncode == 0:
            counts["accepted"] += 1
        elif "Traceback" not in result.stderr and (
                (result.returncode == 2 and len(lines) == 1)  # bad input: one line
                or (result.returncode == 1 and not lines)):  # e.g. an empty plan: invalid
            counts["safe_failures"] += 1
        else:
            counts["internal_errors"] += 1
            if len(examples) < 3:
                examples.append(f"exit {result.returncode}: {' '.join(command)}: "
                                f"{result.stderr.strip()[-160:]}")
    counts["time_s"] = round(time.perf_counter() - start, 2)
    counts["examples"] = examples
    return counts


def sweep(quick: bool, seed: int, cli: int) -> dict[str, dict]:
    scale = 1 if quick else 10
    results: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="coast-z3-hostile-") as tmp:
        folder = Path(tmp)
        classes = {
            "pddl mutations": lambda r: pddl_mutations(r, 40 * scale),
            "pddl nesting depth": lambda r: pddl_depth(r, 10 * scale),
            "pddl names and numbers": lambda r: pddl_tokens(r, 40 * scale),
            "special and binary files": lambda r: files(r, 15 * scale, folder),
            "constraints code": lambda r: constraint_sources(r, 4 * scale),
            "sandbox replies": lambda r: sandbox_replies(r, 30 * scale),
        }
        for offset, (name, make) in enumerate(classes.items()):
            results[name] = run_class(make(random.Random(seed * 1000 + offset)))
        if cli:
            results["command line (files)"] = cli_cases(random.Random(seed * 1000 + 99), cli,
                                                        folder)
    return results


def table(results: dict[str, dict]) -> str:
    lines = [f"{'class':<26} {'tried':>6} {'accepted':>9} {'safe failures':>14} "
             f"{'internal errors':>16} {'time s':>7}"]
    for name, c in results.items():
        lines.append(f"{name:<26} {c['tried']:>6} {c['accepted']:>9} {c['safe_failures']:>14} "
                     f"{c['internal_errors']:>16} {c['time_s']:>7}")
        lines.extend(f"    {example}" for example in c["examples"])
    total = {k: sum(c[k] for c in results.values())
             for k in ("tried", "accepted", "safe_failures", "internal_errors")}
    lines.append(f"{'all':<26} {total['tried']:>6} {total['accepted']:>9} "
                 f"{total['safe_failures']:>14} {total['internal_errors']:>16}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a tenth of the cases")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cli", type=int, default=0, metavar="K",
                        help="also run K hostile files through the command line")
    parser.add_argument("--out", default=None, help="write the counts as JSON here")
    parser.add_argument("--json", action="store_true", help="print the counts as JSON")
    args = parser.parse_args(argv)
    results = sweep(args.quick, args.seed, args.cli)
    payload = {"seed": args.seed, "quick": args.quick, "classes": results}
    if args.out:
        Path(args.out).write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
    sys.stdout.write((json.dumps(payload) if args.json else table(results)) + "\n")
    return 1 if any(c["internal_errors"] for c in results.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
