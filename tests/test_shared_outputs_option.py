"""``--shared-outputs`` / ``--no-shared-outputs`` of ``coast-z3 solve`` and ``bench``: the
choice reaches ``coast_z3.solve`` for the methods of the incremental and viz-coast loops
(their rows and stats say which way they planned), and is bad input for any other."""

from __future__ import annotations

import inspect
import json

import pytest

import coast_z3
from coast_z3.cli import main
from coast_z3.domains import toy
from coast_z3.jsonl import read_jsonl

SOLVE_DEFAULT = inspect.signature(coast_z3.solve).parameters["shared_outputs"].default


def _bench(tmp_path, name: str, *extra: str, methods: str = "incremental,coast") -> list[dict]:
    run = tmp_path / name
    assert main(["bench", "--domains", "toy", "--methods", methods, "--problems", "0",
                 "--out", str(run), "--workers", "0", "--time-limit", "30", "--json",
                 *extra]) == 0
    return read_jsonl(run / "results.jsonl")


@pytest.mark.parametrize("flag,expected", [("--shared-outputs", True),
                                           ("--no-shared-outputs", False),
                                           (None, SOLVE_DEFAULT)])
def test_bench_passes_the_choice_to_the_loop_methods_only(tmp_path, capsys, flag, expected):
    rows = {r["method"]: r for r in _bench(tmp_path, "run", *([flag] if flag else []))}
    assert rows["incremental"]["success"] and rows["coast"]["success"]
    assert rows["incremental"]["shared_outputs"] is expected
    assert "shared_outputs" not in rows["coast"]  # COAST's queue never reads it


def test_a_vlm_chain_passes_the_choice_too(tmp_path, capsys):
    """viz-coast with a provider goes through ``solve_with_vlm``, not ``solve`` directly."""
    script = tmp_path / "script.json"
    script.write_text(json.dumps(["b1 sits on the goal region.",
                                  f"```python\n{toy.REFERENCE_CONSTRAINTS}```"]))
    for flag, expected in (("--shared-outputs", True), ("--no-shared-outputs", False)):
        (row,) = _bench(tmp_path, flag, flag, "--provider", "scripted", "--script",
                        str(script), methods="viz-coast")
        assert row["success"] and row["constraints_source"] == "vlm"
        assert row["shared_outputs"] is expected, flag


def test_solve_passes_the_choice_and_reports_it(capsys):
    for flag, expected in (("--shared-outputs", True), ("--no-shared-outputs", False)):
        assert main(["solve", "--problem", "0", "--method", "incremental", flag,
                     "--json"]) == 0
        payload = json.loads(capsys.readouterr().out)
        assert payload["stats"]["shared_outputs"] is expected, flag


@pytest.mark.parametrize("argv", [
    ["solve", "--method", "coast", "--shared-outputs"],
    ["solve", "--method", "exhaustive", "--no-shared-outputs"],
    ["bench", "--domains", "toy", "--methods", "coast,coast+fd", "--shared-outputs"],
])
def test_the_option_on_methods_that_cannot_use_it_is_bad_input(tmp_path, capsys, argv):
    extra = ["--out", str(tmp_path / "run"), "--workers", "0"] if argv[0] == "bench" else []
    assert main([*argv, *extra]) == 2
    err = capsys.readouterr().err
    assert "--[no-]shared-outputs is for the methods of the incremental and viz-coast" in err
    assert "Traceback" not in err
