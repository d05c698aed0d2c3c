"""The benchmark scripts keep working: one tiny measurement, the summary, resuming."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

from coast_z3.jsonl import read_jsonl

ROOT = Path(__file__).resolve().parents[1]


def _module(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_planner_benchmark_measures_and_summarises(tmp_path):
    bench = _module("planners")
    spec = next(s for s in bench.tasks(quick=True) if s["task"] == "shelf-4+corridor")
    row = bench.measure(spec, "pysat-seq", 10.0)
    assert row["status"] == "solved" and row["valid"] and row["plan_length"] >= 6
    assert row["replan_status"] == ["solved", "solved"]
    base = bench.measure(next(s for s in bench.tasks(True) if s["task"] == "shelf-4"),
                         "pysat-seq", 10.0)
    over = bench.measure_overhead(next(s for s in bench.tasks(True) if s.get("overhead")),
                                  "pysat-seq", 10.0, repeats=1)
    summary = bench.summarise([row, base, over])
    assert summary["invalid_plans"] == [] and summary["replan_warm_over_cold_median"] > 0
    assert "shelf-4+corridor" in bench.table([row, base])
    # resuming: rows already written are kept, a line cut by an interruption is dropped
    out = tmp_path / "rows.jsonl"
    out.write_text(json.dumps(row) + "\n" + '{"task": "cut', encoding="utf-8")
    assert bench._load(out) == [row]


def test_replan_benchmark_compares_both_clause_paths_and_resumes(tmp_path, capsys):
    bench = _module("replan")
    out = tmp_path / "replan.jsonl"
    assert bench.main(["--tasks", "shelf-4+corridor", "--backends", "z3-seq", "--repeats", "1",
                       "--out", str(out)]) == 0
    [row] = read_jsonl(out)
    assert row["task"] == "shelf-4+corridor" and row["same_search"] and row["ratio"] > 0
    assert bench.main(["--tasks", "shelf-4+corridor", "--backends", "z3-seq",
                       "--out", str(out)]) == 0  # resumed: nothing measured again
    assert len(read_jsonl(out)) == 1 and "| shelf-4+corridor | z3-seq |" in capsys.readouterr().out


def test_motion_benchmark_summary_and_resume(tmp_path):
    bench = _module("motion")
    out = tmp_path / "rows.jsonl"
    rows = [{"kind": "checks", "median_us": 70.0},
            {"kind": "ik", "index": 0, "solved": True, "ms": 3.0},
            {"kind": "ik", "index": 1, "solved": False, "ms": 9.0},
            {"kind": "rrt", "index": "0:0", "held": None, "solved": True, "ms": 50.0,
             "recheck_ok": True},
            {"kind": "ompl", "index": "0:0", "held": None, "solved": True, "ms": 100.0,
             "recheck_ok": True},
            {"kind": "rrt", "index": "0:1", "held": None, "skipped": True}]
    out.write_text("\n".join(json.dumps(r) for r in rows) + '\n{"kind": "rr', encoding="utf-8")
    loaded = bench._load(out)
    assert loaded == rows  # the torn line is dropped
    summary = bench.summarise(loaded)
    assert summary["ik_success_rate"] == 0.5 and summary["ik_median_ms"] == 6.0
    assert summary["rrt_success_rate"] == 1.0 and summary["rrt_over_ompl_median"] == 0.5
    assert summary["path_recheck_pass_rate"] == 1.0
    assert "ours / OMPL median planning time: 0.50x" in bench.table(summary)


def test_hostile_sweep_finds_no_internal_error():
    bench = _module("hostile")
    results = bench.sweep(quick=True, seed=1, cli=0)
    assert all(c["internal_errors"] == 0 for c in results.values()), bench.table(results)
    assert all(c["tried"] > 0 and c["safe_failures"] > 0 for c in results.values())
    assert sum(c["accepted"] for c in results.values()) > 0  # valid inputs still pass
    assert "internal errors" in bench.table(results)


def test_shelf_benchmark_table_ratio_and_resume(tmp_path):
    bench = _module("shelf")

    def row(problem, method, solved, failures, planning):
        return {"problem": problem, "blocks": 3, "seed": problem, "method": method,
                "solved": solved, "status": "solved" if solved else "timeout",
                "refinement_failures": failures, "planning_time_s": planning,
                "sampling_time_s": 1.0, "total_time_s": planning + 1.0}

    rows = [row(0, "viz-coast", True, 0, 1.0), row(0, "coast+fd", True, 2, 4.0),
            row(1, "viz-coast", True, 0, 2.0), row(1, "coast+fd", False, 5, 10.0)]
    rows[0]["execution"] = {"ok": True, "reason": "every block where planned"}
    text = bench.table(rows)
    assert "| 3 | 2/2, 0, 1.50 / 1.00 / 2.50" in text and "exec 1/1" in text
    assert ">=4.7x" in text  # median 7.0 over 1.5, a lower bound: one coast+fd timed out
    out = tmp_path / "rows.jsonl"
    out.write_text(json.dumps(rows[0]) + "\n" + '{"problem": 1, "cut', encoding="utf-8")
    assert bench._load(out) == [rows[0]]


def test_shared_outputs_benchmark_runs_both_ways_executes_and_resumes(tmp_path, monkeypatch,
                                                                      capsys):
    bench = _module("shared_outputs")
    out = tmp_path / "runs"
    argv = ["shared_outputs.py", "--out", str(out), "--domains", "packing", "--methods",
            "viz-coast", "--problems", "0", "--time-limit", "60"]
    monkeypatch.setattr("sys.argv", argv)
    assert bench.main() == 0
    own, shared = (read_jsonl(out / mode / "results.jsonl") for mode in ("own", "shared"))
    assert [(r["problem"], r["shared_outputs"], r["success"]) for r in own + shared] == [
        (0, False, True), (0, True, True)]
    assert all(r["execution"]["ok"] for r in own + shared)  # replayed in PyBullet
    assert "| viz-coast | packing | 1/1 | 1/1 | 0 |" in capsys.readouterr().out
    assert bench.main() == 0  # resumes: nothing left to run
    assert len(read_jsonl(out / "shared" / "results.jsonl")) == 1
    monkeypatch.setattr("sys.argv", [*argv, "--table-only"])
    assert bench.main() == 0
    assert "| viz-coast | packing | 1/1 | 1/1 |" in capsys.readouterr().out


def test_pddlstream_examples_benchmark_needs_a_built_checkout(tmp_path, monkeypatch, capsys):
    bench = _module("pddlstream_examples")
    monkeypatch.setattr("sys.argv", ["pddlstream_examples.py", "--pddlstream", str(tmp_path)])
    assert bench.main() == 2
    assert "not a PDDLStream checkout" in capsys.readouterr().err
    rows = [{"example": "kitchen/run.py", "planner": p, "run": i, "wall_s": w,
             "solved": True} for p, i, w in [("coast-z3", 0, 1.0), ("pddlstream", 0, 2.0),
                                             ("coast-z3", 1, 3.0), ("pddlstream", 1, 2.0)]]
    bench._table(rows, ["kitchen/run.py"])
    assert "| kitchen/run.py | 2/2 | 2.00 | 2/2 | 2.00 | 1.00 |" in capsys.readouterr().out
