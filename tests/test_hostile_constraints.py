"""Constraints files and sandbox replies an attacker would write, generated here: Python
nested past its parser, conditions and reasons no walker can follow, replies too large,
too deep or of the wrong shape. Each ends in a ConstraintError (a SandboxError when the
child had to be stopped) naming the file, never a crash of the parent."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from cli_check import assert_clean_failure, run_cli

from coast_z3.constraints.builder import MAX_CONDITION_DEPTH
from coast_z3.constraints.loader import constraints_from_source, load_constraints
from coast_z3.constraints.policy import MAX_SYNTAX_DEPTH, check_untrusted_source
from coast_z3.constraints.reply import (
    MAX_REPLY_BYTES,
    MAX_REPLY_DEPTH,
    check_reply,
    decode_reply,
)
from coast_z3.constraints.sandbox import SandboxLimits, _exchange, _reply, run_sandboxed
from coast_z3.domains import toy
from coast_z3.errors import ConstraintError, SandboxError
from coast_z3.streams.problem import load

LIMITS = SandboxLimits(cpu_s=4, wall_s=10.0, memory_mb=512)
HEAD = "def constraints(c):\n"


@pytest.fixture(scope="module")
def domain():
    return load(toy.benchmark_problem(0)).domain


# ----------------------------------------------------------------------------- the parent's parse


@pytest.mark.parametrize("body", [
    "    x = " + "+".join(["1"] * 100_000) + "\n",   # RecursionError in ast.parse
    "    x = " + "-" * 150_000 + "1\n",               # MemoryError (parser stack overflow)
    "    x = " + "(" * 5000 + "1" + ")" * 5000 + "\n",
    "    x = " + "~" * 985 + "c.fact('holding', 'red')\n",
    "    x = " + "[" * 985 + "]" * 985 + "\n",
], ids=["sum", "unary-minus", "parentheses", "invert-chain", "list"])
@pytest.mark.parametrize("trusted", [False, True])
def test_code_nested_past_the_parser_is_a_constraint_error(body, trusted, domain):
    source = HEAD + body
    with pytest.raises(ConstraintError, match="nest") as info:
        if trusted:
            constraints_from_source(source, domain, filename="deep.py")
        else:
            check_untrusted_source(source, "deep.py")
    assert info.value.filename == "deep.py"


def test_the_syntax_depth_cap_leaves_real_files_alone(domain):
    chain = " & ".join(["c.fact('holding', 'red')"] * (MAX_SYNTAX_DEPTH - 20))
    constraints = run_sandboxed(HEAD + f"    c.never({chain})\n", domain, filename="long.py",
                                limits=LIMITS)
    assert len(constraints) == 1  # the & chain flattens into one conjunction


# ----------------------------------------------------------------------------- what the child builds


@pytest.mark.parametrize("body, fragment", [
    ("    x = c.fact('holding', 'red')\n    for i in range(985):\n        x = ~x\n"
     "    c.never(x)\n", f"more than {MAX_CONDITION_DEPTH} levels"),
    ("    r = 'r'\n    for i in range(985):\n        r = [r]\n"
     "    c.never(c.fact('holding', 'red'), reason=r)\n", "reason is a string, got list"),
    ("    c.never(c.fact('holding', 'red'), reason=7)\n", "reason is a string, got int"),
    ("    c.never(c.fact('holding', 'red'), reason='x' * 100000)\n", "one sentence"),
])
def test_conditions_and_reasons_are_checked_in_the_child_at_their_line(body, fragment, domain):
    with pytest.raises(ConstraintError, match=fragment) as info:
        run_sandboxed(HEAD + body, domain, filename="child.py", limits=LIMITS)
    assert info.value.filename == "child.py" and info.value.line is not None


def test_a_condition_at_the_depth_cap_is_accepted(domain):
    body = ("    x = c.fact('holding', 'red')\n"
            f"    for i in range({MAX_CONDITION_DEPTH - 1}):\n        x = ~x\n    c.never(x)\n")
    assert len(run_sandboxed(HEAD + body, domain, filename="ok.py", limits=LIMITS)) == 1


def test_a_constraint_set_too_large_to_send_is_refused_by_the_child(domain):
    body = ("    for i in range(9000):\n"
            "        c.never(c.fact('holding', 'red'), reason='y' * 1999)\n")
    with pytest.raises(ConstraintError, match="MB as JSON"):
        run_sandboxed(HEAD + body, domain, filename="big.py", limits=LIMITS)


# ----------------------------------------------------------------------------- the parent's read


def _child(script: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", script], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def test_the_parent_reads_at_most_the_cap_of_a_huge_reply():
    # a child that writes 3x the cap: the parent stops reading past the cap (it held 4x a
    # 350 MB reply before), and the reply is refused
    child = _child("import sys\nsys.stdin.read()\nsys.stdout.buffer.write(b'[' * "
                   f"{3 * MAX_REPLY_BYTES})")
    try:
        out, err = _exchange(child, b"{}", wall_s=30)
    finally:
        child.kill()
        child.wait()
    assert len(out) == MAX_REPLY_BYTES + 1
    with pytest.raises(SandboxError, match="grew past"):
        _reply(out, err, -9, "big.py", LIMITS)


def test_a_child_that_never_closes_its_output_is_stopped_at_the_wall_clock():
    child = _child("import sys, time\nsys.stdin.read()\ntime.sleep(60)")
    try:
        with pytest.raises(subprocess.TimeoutExpired):
            _exchange(child, b"{}", wall_s=0.5)
    finally:
        child.kill()
        child.wait()


@pytest.mark.parametrize("depth", [MAX_REPLY_DEPTH + 1, 985, 100_000])
def test_replies_nested_too_deeply_are_refused_before_use(depth):
    with pytest.raises(SandboxError, match="nests more than"):
        decode_reply(b"[" * depth + b"]" * depth, "deep.py")
    assert decode_reply(b"[" * MAX_REPLY_DEPTH + b"]" * MAX_REPLY_DEPTH, "ok.py") == \
        decode_reply(b"[" * MAX_REPLY_DEPTH + b"]" * MAX_REPLY_DEPTH, "ok.py")


# ----------------------------------------------------------------------------- the schema


def _valid(domain) -> dict:
    constraints = constraints_from_source(toy.REFERENCE_CONSTRAINTS, domain, filename="ref.py")
    return {"ok": True, "constraints": constraints.to_dict()}


def _set(reply: dict, path: list, value) -> dict:
    reply = json.loads(json.dumps(reply))
    node = reply
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return reply


@pytest.mark.parametrize("path, value, fragment", [
    (["constraints", "constraints", 0, "reason"], [[["deep"]]], "reason: expected a string"),
    (["constraints", "constraints", 0, "reason"], 5, "reason: expected a string"),
    (["constraints", "constraints", 0, "id"], KeyError, "id: missing"),
    (["constraints", "constraints", 0, "line"], True, "line: expected an integer"),
    (["constraints", "constraints", 0, "kind"], "exec", "kind: expected one of"),
    (["constraints", "constraints", 0, "payload"], "x", "unexpected field 'payload'"),
    (["constraints", "callbacks"], [{"id": "z"}], "callbacks"),
    (["constraints", "version"], "1", "version: expected an integer"),
    (["ok"], "yes", "ok: expected true or false"),
    (["error"], {"kind": "memory"}, "unexpected field 'error'"),
])
def test_schema_violations_are_named_by_their_path(path, value, fragment, domain):
    reply = _valid(domain)
    check_reply(reply, "ref.py")
    with pytest.raises(SandboxError, match=fragment):
        check_reply(_set(reply, path, value), "ref.py")


def test_error_replies_are_checked_too():
    check_reply({"ok": False, "error": {"kind": "constraint", "message": "m", "filename": None,
                                        "line": 3, "column": None}}, "f.py")
    for error in ({"kind": "shell", "message": "m"}, {"kind": "memory", "message": ["m"]},
                  {"kind": "memory", "message": "m", "line": "3"}):
        with pytest.raises(SandboxError, match="malformed"):
            check_reply({"ok": False, "error": error}, "f.py")


# ----------------------------------------------------------------------------- command line


def test_deep_code_through_constraints_check(tmp_path):
    path = tmp_path / "deep.py"
    path.write_text(HEAD + "    x = " + "+".join(["1"] * 100_000) + "\n")
    result = run_cli("constraints", "check", str(path), timeout=60)
    assert "nests too deeply" in assert_clean_failure(result, path, located=False)
    assert result.stdout == ""


def test_a_deep_condition_through_constraints_check_names_its_line(tmp_path):
    path = tmp_path / "chain.py"
    path.write_text(HEAD + "    x = c.fact('holding', 'red')\n    for i in range(985):\n"
                    "        x = ~x\n    c.never(x)\n")
    result = run_cli("constraints", "check", str(path), timeout=60)
    assert f"{path}:5:" in assert_clean_failure(result, path, located=False)


def test_the_reference_file_still_loads_by_every_route(domain, tmp_path):
    path = tmp_path / "ref.py"
    path.write_text(toy.REFERENCE_CONSTRAINTS)
    untrusted = load_constraints(path, domain, trusted=False, limits=LIMITS)
    assert untrusted.to_dict() == load_constraints(path, domain).to_dict()


def test_hostile_code_in_vlm_replies_is_debugged_not_a_crash(tmp_path, capsys):
    from coast_z3.cli import main

    sum_chain = HEAD + "    x = " + "+".join(["1"] * 100_000) + "\n"
    invert_chain = HEAD + ("    x = c.fact('holding', 'red')\n    for i in range(985):\n"
                           "        x = ~x\n    c.never(x)\n")
    replies = ["analysis", *(f"```python\n{code}```" for code in (sum_chain, invert_chain)),
               f"```python\n{toy.REFERENCE_CONSTRAINTS}```"]
    script = tmp_path / "s.json"
    script.write_text(json.dumps(replies))
    out = tmp_path / "c.py"
    code = main(["infer", "--provider", "scripted", "--script", str(script), "--out", str(out),
                 "--json"])
    payload = json.loads(capsys.readouterr().out)
    assert code == 0 and payload["stats"]["versions"] == 3
    assert out.read_text() == toy.REFERENCE_CONSTRAINTS  # the hostile versions never saved
