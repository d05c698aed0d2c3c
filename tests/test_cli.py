"""The command line contract: exit codes, one JSON object with --json, no tracebacks on bad input."""

import json
import subprocess
import sys

import pytest

from coast_z3.cli import main
from coast_z3.domains import classical


@pytest.fixture()
def blocks(tmp_path):
    problem = tmp_path / "p.pddl"
    problem.write_text(classical.blocksworld(4, 1))
    return classical.domain_path("blocksworld"), str(problem)


def _json(capsys):
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.strip()]
    assert len(lines) == 1, out
    return json.loads(lines[0])


def test_plan_json_contract(blocks, capsys):
    assert main(["plan", *blocks, "--json"]) == 0
    payload = _json(capsys)
    assert set(payload) == {"status", "reason", "plan", "cost", "time_s", "stats"}
    assert payload["status"] == "solved"
    assert all(isinstance(step, list) and all(isinstance(x, str) for x in step)
               for step in payload["plan"])
    assert payload["cost"] == len(payload["plan"])
    assert payload["stats"]["validated"] is True and payload["stats"]["planner"] == "pysat"
    assert payload["stats"]["planner_requested"] == "auto"  # the default, a measured choice


def test_plan_text_output_validates(blocks, capsys, tmp_path):
    assert main(["plan", *blocks, "--planner", "bfs"]) == 0
    out = capsys.readouterr().out
    plan_file = tmp_path / "plan.txt"
    plan_file.write_text(out)
    assert main(["validate", *blocks, str(plan_file)]) == 0
    assert "valid plan" in capsys.readouterr().out


def test_unsolvable_exit_1(tmp_path, capsys):
    from test_planners import UNSOLVABLE

    (tmp_path / "d.pddl").write_text(UNSOLVABLE)
    (tmp_path / "p.pddl").write_text("(define (problem x) (:domain u) (:goal (and (p) (q))))")
    assert main(["plan", str(tmp_path / "d.pddl"), str(tmp_path / "p.pddl"), "--json"]) == 1
    assert _json(capsys)["status"] == "unsolvable"


def test_timeout_exit_1(tmp_path, capsys):
    (tmp_path / "p.pddl").write_text(classical.blocksworld(14, 3))
    code = main(["plan", classical.domain_path("blocksworld"), str(tmp_path / "p.pddl"),
                 "--planner", "bfs", "--time-limit", "0.2", "--json"])
    assert code == 1
    assert _json(capsys)["status"] == "timeout"


def test_bad_pddl_exit_2_without_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.pddl"
    bad.write_text("(define (domain d)\n  (:predicates (p)\n")
    assert main(["plan", str(bad), str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:2:3: unbalanced '('" in err and "Traceback" not in err
    assert main(["plan", str(bad), str(bad), "--json"]) == 2
    payload = _json(capsys)
    assert payload["status"] == "error" and "bad.pddl:2:3" in payload["reason"]


def test_validate_invalid_plan_exit_1(blocks, tmp_path, capsys):
    plan = tmp_path / "plan.txt"
    plan.write_text("(stack b1 b1)\n")
    assert main(["validate", *blocks, str(plan), "--json"]) == 1
    payload = _json(capsys)
    assert payload["valid"] is False and payload["failed_step"] == 1
    assert "precondition not satisfied" in payload["reason"]


def test_validate_bad_plan_file_exit_2(blocks, tmp_path, capsys):
    plan = tmp_path / "plan.txt"
    plan.write_text("(stack b1 b1\n")
    assert main(["validate", *blocks, str(plan)]) == 2
    assert "plan.txt:1:1" in capsys.readouterr().err
    assert main(["validate", *blocks, str(tmp_path / "missing.txt")]) == 2


@pytest.mark.parametrize("planner", ["bfs", "z3", "pysat"])
@pytest.mark.parametrize("encoding", [None, "seq", "exists"])
def test_plan_backends_and_encodings(blocks, capsys, planner, encoding):
    argv = ["plan", *blocks, "--planner", planner, "--json"]
    if encoding:
        argv += ["--encoding", encoding]
    code = main(argv)
    payload = _json(capsys)
    if planner == "bfs" and encoding:
        assert code == 2 and "does not take option(s) encoding" in payload["reason"]
        return
    assert code == 0 and payload["status"] == "solved" and payload["stats"]["validated"]
    if encoding:
        assert payload["stats"]["encoding"] == encoding


def test_unknown_planner_exit_2(blocks, capsys):
    assert main(["plan", *blocks, "--planner", "nope"]) == 2
    assert "unknown planner 'nope'" in capsys.readouterr().err


def test_list_backends_json(capsys):
    assert main(["list-backends", "--json"]) == 0
    names = {row["name"] for row in _json(capsys)["backends"]}
    assert "bfs" in names


@pytest.fixture()
def shelf(tmp_path):
    problem = tmp_path / "shelf.pddl"
    problem.write_text(classical.shelf(5, 0))
    return classical.domain_path("shelf"), str(problem)


@pytest.mark.parametrize("planner", ["z3", "pysat"])
def test_plan_with_constraints_file(shelf, tmp_path, capsys, planner):
    rules = tmp_path / "corridor.py"
    rules.write_text(classical.SHELF_CORRIDOR)
    assert main(["plan", *shelf, "--json", "--planner", planner]) == 0
    short = _json(capsys)["plan"]
    assert main(["plan", *shelf, "--json", "--planner", planner,
                 "--constraints", str(rules)]) == 0
    payload = _json(capsys)
    assert len(payload["plan"]) > len(short) and payload["stats"]["constraints"] == 2


def test_constraints_file_errors_exit_2(shelf, tmp_path, capsys):
    rules = tmp_path / "bad.py"
    rules.write_text("def constraints(c):\n    c.never(c.fact('levitating', '?b'))\n")
    assert main(["plan", *shelf, "--constraints", str(rules)]) == 2
    err = capsys.readouterr().err
    assert f"{rules}:2:" in err and "unknown predicate 'levitating'" in err
    assert "Traceback" not in err


def test_unsat_constraints_report_the_core(shelf, tmp_path, capsys):
    rules = tmp_path / "hands-off.py"
    rules.write_text("def constraints(c):\n"
                     "    c.never(c.fact('holding', 'red'), reason='hands off', id='h')\n")
    assert main(["plan", *shelf, "--json", "--constraints", str(rules), "--time-limit",
                 "20"]) == 1
    payload = _json(capsys)
    assert payload["status"] == "unsolvable"
    assert payload["stats"]["diagnostics"]["conflicting_constraints"][0]["id"] == "h"


def test_no_command_is_usage_error(capsys):
    assert main([]) == 2


def test_console_script_and_module_entry_point_load_little(tmp_path):
    shelf_pddl = classical.domain_path("shelf")
    problem = tmp_path / "shelf-6.pddl"
    problem.write_text(classical.shelf(6, 0))
    code = ("import sys; from coast_z3.cli import main; "
            f"rc = main(['plan', {shelf_pddl!r}, {str(problem)!r}, '--json']); "
            "heavy = sorted(m for m in ('numpy', 'pybullet', 'anthropic', 'openai', 'PIL') "
            "if m in sys.modules); print(heavy, file=sys.stderr); sys.exit(rc)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.strip().endswith("[]"), proc.stderr
    proc = subprocess.run([sys.executable, "-m", "coast_z3", "list-backends"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "bfs" in proc.stdout


SOLVE_STATS = {"refinement_failures", "planning_time_s", "sampling_time_s", "prompting_time_s",
               "total_time_s", "planner_calls", "constraints_learned", "method", "planner"}


def test_solve_json_contract(capsys, tmp_path):
    assert main(["solve", "--domain", "toy", "--problem", "3", "--planner", "pysat",
                 "--json"]) == 0
    payload = _json(capsys)
    assert set(payload) == {"status", "reason", "plan", "cost", "time_s", "stats"}
    assert payload["status"] == "solved" and set(payload["stats"]) >= SOLVE_STATS
    assert payload["plan"][0][0] == "pick" and isinstance(payload["plan"][0][2], float)
    from coast_z3.refine.phases import PHASES

    phases = {f"{name}_time_s" for name in PHASES}
    assert phases <= set(payload["stats"]) and "other_time_s" in payload["stats"]
    rules = tmp_path / "rules.py"
    from coast_z3.domains import toy

    rules.write_text(toy.REFERENCE_CONSTRAINTS)
    assert main(["solve", "--problem", "3", "--method", "viz-coast", "--constraints",
                 str(rules), "--planner", "pysat", "--json"]) == 0
    guided = _json(capsys)
    assert guided["stats"]["refinement_failures"] == 0
    assert guided["stats"]["method"] == "viz-coast"


@pytest.mark.parametrize("argv,message", [
    (["solve", "--domain", "kitchen"], "unknown domain 'kitchen'"),
    (["solve", "--problem", "30"], "problems 0 to 29"),
    (["solve", "--problem", "p.pddl"], "is an index into the toy benchmark set"),
    (["solve", "--coast-encoding", "flags"], "--coast-encoding is for the coast methods"),
])
def test_solve_bad_input_exit_2(capsys, argv, message):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_constraints_check_prints_the_set_and_rejects_with_exit_2(tmp_path, capsys):
    from coast_z3.domains import toy

    good = tmp_path / "good.py"
    good.write_text(toy.REFERENCE_CONSTRAINTS)
    assert main(["constraints", "check", str(good), "--domain", "toy", "--problem", "3"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert [c["id"] for c in printed["constraints"]] == ["goal-occupied"]
    bad = tmp_path / "bad.py"
    bad.write_text("def constraints(c):\n    c.never(c.fact('holding', 'nobody'))\n")
    assert main(["constraints", "check", str(bad), "--problem", "0", "--json"]) == 2
    rejected = json.loads(capsys.readouterr().out)
    assert rejected["status"] == "rejected" and rejected["line"] == 2
    assert "unknown object 'nobody'" in rejected["reason"]


def test_constraints_check_trust_allows_raw_callbacks(tmp_path, capsys):
    raw = tmp_path / "raw.py"
    raw.write_text("def constraints(c):\n    @c.z3\n    def r(step, v):\n        return True\n")
    assert main(["constraints", "check", str(raw)]) == 2
    assert "trusted" in capsys.readouterr().err
    assert main(["constraints", "check", str(raw), "--trust"]) == 0
    assert "raw Z3 callback" in capsys.readouterr().err


def test_render_writes_a_png(tmp_path, capsys):
    out = tmp_path / "scene.png"
    assert main(["render", "--domain", "toy", "--problem", "29", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["render", "--domain", "toy", "--problem", "30", "--out", str(out)]) == 2
    assert main(["render", "--domain", "nowhere", "--out", str(out)]) == 2


def test_render_a_pybullet_scene(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "shelf.png"
    assert main(["render", "--domain", "shelf-demo", "--problem", "7", "--out", str(out)]) == 0
    image = Image.open(out)
    assert image.size == (640, 480)
    assert len(image.convert("RGB").getcolors(maxcolors=1 << 20)) > 100  # not a blank frame
    assert main(["render", "--domain", "shelf-demo", "--problem", "31", "--out", str(out)]) == 2


def test_solve_with_coast_reports_the_backend(capsys):
    assert main(["solve", "--problem", "2", "--method", "coast", "--json"]) == 0
    payload = _json(capsys)
    assert payload["stats"]["method"] == "coast" and payload["stats"]["planner"] == "pysat"
    assert payload["stats"]["refinement_failures"] >= 1 and set(payload["stats"]) >= SOLVE_STATS
    assert payload["stats"]["coast_encoding"] == "relevant"  # coast's default
    assert main(["solve", "--problem", "2", "--method", "coast+fd", "--json"]) == 0
    assert _json(capsys)["stats"]["coast_encoding"] == "timesteps"  # the paper's baseline
    assert main(["solve", "--problem", "2", "--method", "coast+z3", "--coast-encoding", "flags",
                 "--json"]) == 0
    assert _json(capsys)["stats"]["coast_encoding"] == "flags"


def test_example_writes_files_that_plan_and_validate(capsys, tmp_path):
    assert main(["example", "shelf", "--size", "5", "--out", str(tmp_path)]) == 0
    assert {p.name for p in tmp_path.iterdir()} == {"domain.pddl", "problem.pddl",
                                                    "shelf_rules.py"}
    capsys.readouterr()
    assert main(["plan", str(tmp_path / "domain.pddl"), str(tmp_path / "problem.pddl"),
                 "--constraints", str(tmp_path / "shelf_rules.py"), "--json"]) == 0
    assert _json(capsys)["status"] == "solved"


@pytest.mark.parametrize("argv,message", [
    (["example", "sokoban"], "unknown example 'sokoban'"),
    (["example", "shelf", "--size", "40"], "between 1 and 11 blocks"),
])
def test_example_bad_input_exit_2(capsys, argv, message, tmp_path):
    assert main([*argv, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


def test_a_baseline_that_fixes_its_planner_refuses_another(capsys):
    assert main(["solve", "--method", "coast+fd", "--planner", "z3"]) == 2
    assert "fixes its planner (fd)" in capsys.readouterr().err


def test_solve_prints_named_values_and_logs_the_loop_with_v(capsys, caplog):
    import logging

    with caplog.at_level(logging.INFO, logger="coast_z3.refine"):
        assert main(["solve", "--problem", "12", "--planner", "pysat"]) == 0
    out = capsys.readouterr().out
    assert "place red" in out and out.split("place red")[1].split()[1] == "goal"
    assert any(r.message.startswith("plan 1: ") for r in caplog.records)
    assert any(r.message.startswith("refinement failure 1: ") for r in caplog.records)
    assert any(r.message.startswith("learned: never ") for r in caplog.records)


def test_a_long_solve_shows_one_progress_line_on_a_terminal():
    import io
    import logging

    from coast_z3 import progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    screen = Terminal()
    line = progress.attach(screen)
    assert line is not None and progress.attach(io.StringIO()) is None  # pipes get none
    line.after_s = 0.0
    log = logging.getLogger("coast_z3.refine")
    log.info("plan %d: %s", 1, "(pick a)")
    log.info("refinement failure %d: %s", 1, "no IK")
    log.info("learned: never (pick a) when always")
    progress.detach(line)
    shown = screen.getvalue()
    assert shown.startswith("\rsolving: 1 plan(s), 0 refinement failure(s)")
    assert "\rsolving: 1 plan(s), 1 refinement failure(s)" in shown and shown.endswith("\n")
    assert log.propagate and log.level == logging.NOTSET  # as it was
