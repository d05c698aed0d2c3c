"""The benchmark scripts keep working: one tiny measurement, the summary, resuming."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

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
