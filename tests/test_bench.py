"""coast-z3 bench on the toy domain: the row schema, resuming after a kill, error rows, the
process pool, a dead worker, the Dask executor, and a VLM chain that prompts once."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from coast_z3.bench.rows import TASK_PLANNING_PHASES, check_row, row_key
from coast_z3.cli import main
from coast_z3.domains import toy
from coast_z3.jsonl import read_jsonl

ROOT = Path(__file__).resolve().parents[1]

#: methods for the harness tests: a real toy solve, then something a test needs
PLUGIN = textwrap.dedent('''
    import os
    import time

    import coast_z3
    from coast_z3.bench.methods import MethodSpec, register_method


    def _solve(request):
        return coast_z3.solve(request.problem(), method="incremental", seed=request.seed,
                              max_time=request.max_time)


    def slow(request):
        solution = _solve(request)
        time.sleep(0.6)  # time for a test to kill the run between rows
        return solution


    def broken(request):
        if request.index == 5:
            raise RuntimeError("broken on purpose at problem 5")
        return _solve(request)


    def crash(request):
        if request.index == 5:
            os._exit(7)  # the worker process dies, as on a segfault
        return _solve(request)


    def stuck(request):
        time.sleep(60)


    register_method(MethodSpec("t-slow", "incremental, then a pause", slow))
    register_method(MethodSpec("t-broken", "raises on problem 5", broken))
    register_method(MethodSpec("t-crash", "kills its process on problem 5", crash))
    register_method(MethodSpec("t-stuck", "never returns", stuck))
''')


@pytest.fixture()
def plugin(tmp_path, monkeypatch):
    from coast_z3.bench import methods

    monkeypatch.setattr(methods, "_METHODS", dict(methods._METHODS))
    monkeypatch.setattr(methods, "_plugins_loaded", set(methods._plugins_loaded))
    path = tmp_path / "bench_plugin.py"
    path.write_text(PLUGIN, encoding="utf-8")
    return str(path)


def _rows(run: Path) -> list[dict]:
    return read_jsonl(run / "results.jsonl")


def _bench(*args: str, capsys, plugin: str | None = None) -> dict:
    capsys.readouterr()
    prefix = ["--plugin", plugin] if plugin else []
    assert main([*prefix, "bench", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_rows_fit_the_schema_and_measure_every_method_alike(tmp_path, capsys):
    run = tmp_path / "run"
    payload = _bench("--domains", "toy", "--methods", "viz-coast,incremental,vlm-only",
                     "--constraints-from", "reference", "--problems", "0,5", "--out", str(run),
                     "--workers", "0", "--time-limit", "30", capsys=capsys)
    assert any("skipped vlm-only" in m for m in payload["skipped"])
    rows = _rows(run)
    assert sorted((r["label"], r["problem"]) for r in rows) == [
        ("incremental", 0), ("incremental", 5), ("viz-coast[reference]", 0),
        ("viz-coast[reference]", 5)]
    for row in rows:
        assert check_row(row) == [], row
        assert row["status"] == "solved" and row["success"]
        assert row["size"] == toy.BENCHMARK[row["problem"]][0]
        planning = sum(row["phases"][p] for p in TASK_PLANNING_PHASES)
        assert row["task_planning_time_s"] == pytest.approx(planning, abs=1e-5)
        assert row["versions"]["coast_z3"] and row["machine"]["cores"] >= 1
    viz = [r for r in rows if r["method"] == "viz-coast"]
    assert all(r["constraints_source"] == "reference" and r["constraint_version"] == 1
               and r["refinement_failures"] == 0 and r["model"] is None for r in viz)
    # the reference file removes the failure incremental meets: a comparison that can fail
    assert all(r["refinement_failures"] >= 1 for r in rows if r["method"] == "incremental")
    assert {s["label"] for s in payload["summary"]} == {"incremental", "viz-coast[reference]"}


def test_vlm_methods_without_a_vlm_or_a_file_are_skipped(tmp_path, capsys):
    payload = _bench("--domains", "toy", "--methods", "viz-coast,no-feedback",
                     "--problems", "0", "--out", str(tmp_path / "run"), "--workers", "0",
                     capsys=capsys)
    assert payload["new_rows"] == 0 and len(payload["skipped"]) == 2
    assert "never reported as a VLM's" in " ".join(payload["skipped"])


def test_bad_bench_options_are_bad_input(tmp_path, capsys):
    out = str(tmp_path / "run")
    for args in (["--domains", "nope"], ["--domains", "toy", "--methods", "nope"],
                 ["--domains", "toy", "--problems", "40"],
                 ["--domains", "toy", "--problems", "a:b"],
                 ["--domains", "toy", "--constraints-from", str(tmp_path / "none")]):
        assert main(["bench", *args, "--out", out, "--workers", "0"]) == 2, args
        assert "Traceback" not in capsys.readouterr().err


def test_a_run_killed_mid_way_resumes_without_duplicates(tmp_path, plugin, capsys):
    run = tmp_path / "run"
    command = [sys.executable, "-m", "coast_z3", "--plugin", plugin, "bench", "--domains",
               "toy", "--methods", "t-slow", "--problems", "0:30:5", "--out", str(run),
               "--workers", "1", "--time-limit", "30"]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    child = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, start_new_session=True)
    results = run / "results.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if results.exists() and results.read_text().count("\n") >= 2:
            break
        time.sleep(0.05)
    os.killpg(child.pid, signal.SIGKILL)  # the bench and its worker, mid-run
    child.wait()
    before = _rows(run)
    assert 2 <= len(before) < 6
    with results.open("a") as handle:  # what a kill inside a write leaves
        handle.write('{"schema": 1, "label": "t-slow", "domain": "to')
    payload = _bench("--domains", "toy", "--methods", "t-slow", "--problems", "0:30:5",
                     "--out", str(run), "--workers", "0", "--time-limit", "30",
                     capsys=capsys, plugin=plugin)
    assert payload["already_done"] == len(before)
    rows = _rows(run)
    keys = [row_key(r) for r in rows]
    assert len(keys) == len(set(keys)) == 6
    assert sorted(r["problem"] for r in rows) == [0, 5, 10, 15, 20, 25]
    assert results.read_text().endswith("\n")
    assert all(line.startswith("{") and line.endswith("}")
               for line in results.read_text().splitlines())
    assert all(check_row(r) == [] for r in rows)
    assert json.loads((run / "runs.jsonl").read_text().splitlines()[-1])["already_done"] \
        == len(before)


def test_a_crashing_problem_is_an_error_row_and_the_run_goes_on(tmp_path, plugin, capsys):
    run = tmp_path / "run"
    assert main(["--plugin", plugin, "bench", "--domains", "toy", "--methods", "t-broken",
                 "--problems", "0,5,10", "--out", str(run), "--workers", "0"]) == 0
    rows = {r["problem"]: r for r in _rows(run)}
    assert rows[5]["status"] == "error" and not rows[5]["success"]
    assert "RuntimeError: broken on purpose at problem 5" in rows[5]["traceback"]
    assert rows[5]["reason"] == "RuntimeError: broken on purpose at problem 5"
    assert rows[0]["status"] == rows[10]["status"] == "solved"
    assert check_row(rows[5]) == []
    # resuming skips the error row; --retry-errors runs it again, without a duplicate
    capsys.readouterr()
    assert main(["--plugin", plugin, "bench", "--domains", "toy", "--methods", "t-broken",
                 "--problems", "0,5,10", "--out", str(run), "--workers", "0",
                 "--retry-errors"]) == 0
    again = _rows(run)
    assert len(again) == 3 and sorted(r["problem"] for r in again) == [0, 5, 10]


def test_the_process_pool_spreads_units_and_survives_a_dead_worker(tmp_path, plugin):
    run = tmp_path / "run"
    assert main(["--plugin", plugin, "bench", "--domains", "toy", "--methods",
                 "t-crash,incremental", "--problems", "0,5,10", "--out", str(run),
                 "--workers", "2", "--time-limit", "30"]) == 0
    rows = _rows(run)
    assert len(rows) == 6 and len({row_key(r) for r in rows}) == 6
    dead = next(r for r in rows if r["label"] == "t-crash" and r["problem"] == 5)
    assert dead["status"] == "error" and "worker process died (exit code 7)" in dead["reason"]
    assert all(r["status"] == "solved" for r in rows if r is not dead)
    assert len({r["worker"] for r in rows if r is not dead}) >= 2  # two processes worked
    assert all(r["worker"].split(":")[1] != str(os.getpid()) for r in rows if r is not dead)


def test_the_watchdog_kills_a_problem_past_its_limit(tmp_path, plugin, monkeypatch):
    from coast_z3.bench import executors

    monkeypatch.setattr(executors, "grace_s", lambda limit: 0.5)
    run = tmp_path / "run"
    began = time.monotonic()
    assert main(["--plugin", plugin, "bench", "--domains", "toy", "--methods", "t-stuck",
                 "--problems", "0", "--out", str(run), "--workers", "1",
                 "--time-limit", "1"]) == 0
    assert time.monotonic() - began < 30
    (row,) = _rows(run)
    assert row["status"] == "timeout" and "watchdog" in row["reason"]


def test_dask_local_cluster_runs_the_same_rows(tmp_path):
    distributed = pytest.importorskip("distributed")
    from coast_z3.bench.executors import DaskExecutor
    from coast_z3.bench.plan import BenchConfig
    from coast_z3.bench.runner import run_bench

    run = tmp_path / "run"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        config = BenchConfig(("toy",), ("incremental", "viz-coast"), str(run),
                             problems="0,5", constraints_from="reference", time_limit=30.0)
        outcome = run_bench(config, DaskExecutor(cluster.scheduler_address))
        assert outcome.new_rows == 4
        # the same command again on the cluster: nothing left to do
        assert run_bench(config, DaskExecutor(cluster.scheduler_address)).new_rows == 0
    rows = _rows(run)
    assert len({row_key(r) for r in rows}) == 4 and all(r["success"] for r in rows)
    assert all(check_row(r) == [] for r in rows)
    assert all(r["worker"].split(":")[1] != str(os.getpid()) for r in rows)


def test_a_vlm_chain_prompts_once_and_carries_its_constraints(tmp_path, capsys):
    analysis = "The goal region is occupied by b1, so b1 must move before red is placed."
    good = f"```python\n{toy.REFERENCE_CONSTRAINTS}```"
    script = tmp_path / "script.json"
    script.write_text(json.dumps([analysis, good]))
    run = tmp_path / "run"
    payload = _bench("--domains", "toy", "--methods", "viz-coast", "--problems", "0,5,10",
                     "--provider", "scripted", "--script", str(script), "--out", str(run),
                     "--workers", "1", "--seeds", "0", capsys=capsys)
    assert payload["new_rows"] == 3 and payload["skipped"] == []
    rows = sorted(_rows(run), key=lambda r: r["problem"])
    assert [r["label"] for r in rows] == ["viz-coast"] * 3
    assert all(r["constraints_source"] == "vlm" and r["model"] == "scripted" for r in rows)
    assert [r["prompts"] for r in rows] == [2, 0, 0]  # prompted once, on the first problem
    assert rows[0]["constraint_updates"] == 1 and rows[0]["constraint_version"] == 1
    assert all(r["success"] and r["refinement_failures"] == 0 for r in rows)
    chain = run / "vlm" / "viz-coast" / "toy-seed0"
    assert (chain / "transcript.jsonl").is_file() and (chain / "after-10.py").is_file()


def test_units_label_every_constraints_source_and_chain_vlm_methods(tmp_path):
    from coast_z3.bench.plan import BenchConfig, VLMOptions, plan_units

    files = tmp_path / "files"
    files.mkdir()
    (files / "toy.py").write_text(toy.REFERENCE_CONSTRAINTS)
    script = tmp_path / "script.json"
    script.write_text("[]")
    vlm = VLMOptions("scripted", model="m1", script=str(script))
    for origin, has_vlm, label, source in (
            ("reference", False, "viz-coast[reference]", "reference"),
            (str(files), False, "viz-coast[files]", f"files:{files.resolve()}"),
            ("reference", True, "viz-coast[reference+vlm]", "reference+vlm"),
            (None, True, "viz-coast", "vlm")):
        config = BenchConfig(("toy",), ("viz-coast", "incremental"), str(tmp_path / "run"),
                             problems="10,0,5", seeds=(0, 1), constraints_from=origin,
                             vlm=vlm if has_vlm else None)
        units, skipped = plan_units(config)
        assert skipped == []
        viz = [u for u in units if u.method == "viz-coast"]
        assert {u.label for u in viz} == {label} and {u.constraints_source for u in viz} == {
            source}
        if has_vlm:  # one chain per seed, over the problems in order of size
            assert [[p.index for p in u.problems] for u in viz] == [[0, 5, 10], [0, 5, 10]]
            assert {u.model for u in viz} == {"m1"}
        else:  # one unit per problem: they spread over the workers
            assert sorted(len(u.problems) for u in viz) == [1] * 6
        assert all(u.label == "incremental" and u.model is None and u.constraints_text is None
                   for u in units if u.method == "incremental")
    # a key already in the results is not planned again
    done = {("incremental", "toy", 5, 1, None)}
    units, _ = plan_units(BenchConfig(("toy",), ("incremental",), str(tmp_path / "r"),
                                      problems="0,5", seeds=(0, 1)), done)
    assert sorted((u.problems[0].index, u.seed) for u in units) == [(0, 0), (0, 1), (5, 0)]


def test_the_displays_show_progress_and_the_summary():
    import io

    from coast_z3.bench.display import LineDisplay, RichDisplay, summary_text
    from coast_z3.bench.plan import Problem, WorkUnit
    from coast_z3.bench.summary import summarise

    rows = [json.loads(line) for line in
            (ROOT / "tests/fixtures/bench/results.jsonl").read_text().splitlines()[:3]]
    unit = WorkUnit(rows[0]["label"], rows[0]["method"], "reference", "toy", 0,
                    (Problem(0, 2),), "auto", 30.0, 100, 5)
    displays: list = [LineDisplay(io.StringIO()), RichDisplay(io.StringIO())]
    for display in displays:
        display("plan", (len(rows), 0, ["skipped vlm-only: it needs a VLM"]))
        display("start", (unit, unit.problems[0]))
        for row in rows:
            display("row", row)
        display.close()
        shown = (display.stream if isinstance(display, LineDisplay)
                 else display.console.file).getvalue()
        assert "skipped vlm-only" in shown and "3 problem run(s) to do" in shown
        if isinstance(display, LineDisplay):
            assert f"[3/3] {rows[2]['label']} toy/{rows[2]['problem']} seed" in shown
    text = summary_text(summarise(rows))
    assert text.splitlines()[0].split()[:3] == ["domain", "method", "solved"]
    assert rows[0]["label"] in text and "averaged over solved problems" in text


def test_the_vlm_robustness_preset_is_the_papers_study(tmp_path):
    from coast_z3.bench.plan import plan_units
    from coast_z3.cli import bench_config, build_parser

    script = tmp_path / "script.json"
    script.write_text("[]")
    args = build_parser().parse_args(["bench", "--preset", "vlm-robustness", "--provider",
                                      "scripted", "--script", str(script), "--model", "m",
                                      "--out", str(tmp_path / "run")])
    config = bench_config(args)
    assert config.domains == ("shelf",) and config.methods == ("viz-coast",)
    assert config.feedback_size == 1 and config.seeds == tuple(range(20))
    units, skipped = plan_units(config)
    assert skipped == [] and len(units) == 20  # 20 trials, each one chain
    assert {tuple(p.size for p in u.problems) for u in units} == {(4, 5, 6, 7)}
    assert {u.feedback_size for u in units} == {1} and {u.label for u in units} == {
        "viz-coast"}


def test_sigterm_stops_the_run_and_its_workers(tmp_path, plugin):
    run = tmp_path / "run"
    command = [sys.executable, "-m", "coast_z3", "--plugin", plugin, "bench", "--domains",
               "toy", "--methods", "t-slow", "--problems", "0:30:5", "--out", str(run),
               "--workers", "1"]
    child = subprocess.Popen(command, env=dict(os.environ, PYTHONPATH=str(ROOT)),
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    results = run / "results.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (results.exists() and results.read_text()):
        time.sleep(0.05)
    child.send_signal(signal.SIGTERM)  # the bench only, not its process group
    assert child.wait(timeout=30) == 1 and "interrupted" in child.stderr.read()
    worker = int(_rows(run)[0]["worker"].split(":")[1])
    for _ in range(100):  # the worker is stopped with the run, not left running alone
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        pytest.fail(f"worker {worker} still runs after the bench was stopped")


REPLAY_PLUGIN = textwrap.dedent('''
    import dataclasses
    from types import SimpleNamespace

    from coast_z3.domains.registry import get_domain, register_domain


    def replay(index, plan, gif):
        if index == 5:
            raise RuntimeError("the replay broke on purpose")
        names = [action.name for action in plan]
        return SimpleNamespace(ok=index == 0, reason=f"replayed {len(names)} action(s)")


    register_domain("toy-replay", lambda: dataclasses.replace(
        get_domain("toy"), name="toy-replay", execute=replay), replace=True)
''')


def test_bench_execute_replays_each_solved_plan_and_records_it(tmp_path, capsys):
    """``bench --execute``: every solved plan of a domain with physics is replayed after
    the solve, its verdict in the row (``execution``), in the summary (executed ok) and in
    the progress line; a replay that raises is a failed execution, not an error row."""
    from coast_z3.domains import registry

    plugin = tmp_path / "replay_plugin.py"
    plugin.write_text(REPLAY_PLUGIN, encoding="utf-8")
    run = tmp_path / "run"
    try:
        payload = _bench("--domains", "toy-replay", "--methods", "viz-coast",
                         "--constraints-from", "reference", "--problems", "0,1,5",
                         "--out", str(run), "--workers", "0", "--time-limit", "30",
                         "--execute", capsys=capsys, plugin=str(plugin))
    finally:
        registry._FACTORIES.pop("toy-replay", None)
    rows = {r["problem"]: r for r in _rows(run)}
    assert all(r["status"] == "solved" for r in rows.values())
    assert rows[0]["execution"]["ok"] is True
    assert rows[0]["execution"]["reason"] == f"replayed {rows[0]['plan_length']} action(s)"
    assert rows[1]["execution"]["ok"] is False
    assert rows[5]["execution"]["ok"] is False and "broke on purpose" in (
        rows[5]["execution"]["traceback"])
    (summary,) = payload["summary"]
    assert summary["executed"] == 3 and summary["executed_ok"] == 1
    # without --execute no replay runs and rows say nothing about one
    run2 = tmp_path / "run2"
    assert main(["bench", "--domains", "toy", "--methods", "viz-coast", "--constraints-from",
                 "reference", "--problems", "0", "--out", str(run2), "--workers", "0",
                 "--json"]) == 0
    assert "execution" not in _rows(run2)[0]
