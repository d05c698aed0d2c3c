"""The method registry: one list for list-methods, solve and bench; a user's method registers
and runs through the same commands."""

from __future__ import annotations

import json
import textwrap

import pytest

from coast_z3.bench import methods
from coast_z3.cli import main
from coast_z3.errors import CoastZ3Error

BUILTIN = ("viz-coast", "coast+fd", "coast+z3", "incremental", "vlm-only", "no-feedback",
           "coast", "exhaustive")

#: a user's plugin: the incremental loop on the Z3 backend, under a name of its own
PLUGIN = textwrap.dedent('''
    import coast_z3
    from coast_z3.bench.methods import MethodSpec, register_method


    def run(request):
        return coast_z3.solve(request.problem(), method="incremental", planner="z3",
                              max_time=request.max_time, seed=request.seed,
                              max_refinement_failures=request.max_failures)


    register_method(MethodSpec("incremental-z3", "incremental on the Z3 backend", run,
                               planner="z3"))
''')


@pytest.fixture()
def registry(monkeypatch):
    """A copy of the registry for one test: a plugin registered here stays here."""
    monkeypatch.setattr(methods, "_METHODS", dict(methods._METHODS))
    monkeypatch.setattr(methods, "_plugins_loaded", set(methods._plugins_loaded))
    return methods


def _json(capsys):
    lines = [line for line in capsys.readouterr().out.splitlines() if line.strip()]
    assert len(lines) == 1, lines
    return json.loads(lines[0])


def test_list_methods_reads_the_registry(capsys, registry):
    assert main(["list-methods", "--json"]) == 0
    rows = {r["name"]: r for r in _json(capsys)["methods"]}
    assert tuple(rows) == BUILTIN == registry.method_names()
    assert rows["vlm-only"]["needs_vlm"] and rows["no-feedback"]["needs_vlm"]
    assert rows["viz-coast"]["vlm"] == "optional" and rows["viz-coast"]["carries"]
    assert rows["coast+fd"]["planner"] == "fd" and not rows["coast+fd"]["takes_constraints"]


def test_a_plugin_method_lists_and_solves(tmp_path, capsys, registry):
    plugin = tmp_path / "my_methods.py"
    plugin.write_text(PLUGIN, encoding="utf-8")
    assert main(["--plugin", str(plugin), "list-methods"]) == 0
    assert "incremental-z3" in capsys.readouterr().out
    assert main(["--plugin", str(plugin), "solve", "--domain", "toy", "--problem", "0",
                 "--method", "incremental-z3", "--json"]) == 0
    payload = _json(capsys)
    assert payload["status"] == "solved"
    assert payload["stats"]["method"] == "incremental-z3"
    assert payload["stats"]["planner"] == "z3"  # the plugin's choice, not the default pysat
    # the method fixes its planner: another one is refused, as for coast+fd
    assert main(["--plugin", str(plugin), "solve", "--method", "incremental-z3",
                 "--planner", "pysat"]) == 2


def test_unknown_method_is_bad_input_naming_the_registered_ones(capsys, registry):
    assert main(["solve", "--domain", "toy", "--method", "nope"]) == 2
    err = capsys.readouterr().err
    assert "unknown method 'nope'" in err and "coast+fd" in err and "Traceback" not in err


def test_register_method_checks_names_and_duplicates(registry):
    spec = registry.get_method("incremental")
    with pytest.raises(CoastZ3Error, match="already registered"):
        registry.register_method(spec)
    with pytest.raises(CoastZ3Error, match="one word"):
        registry.register_method(methods.MethodSpec("a b", "x", spec.run))
    registry.register_method(methods.MethodSpec("incremental", "mine", spec.run),
                             replace=True)
    assert registry.get_method("incremental").description == "mine"


def test_plugin_env_and_missing_plugin(tmp_path, monkeypatch, registry):
    plugin = tmp_path / "env_plugin.py"
    plugin.write_text(PLUGIN, encoding="utf-8")
    monkeypatch.setenv(methods.PLUGIN_ENV, str(plugin))
    assert "incremental-z3" in registry.method_names()
    with pytest.raises(CoastZ3Error, match="not an importable module"):
        registry.load_plugin("no_such_module_here")
    with pytest.raises(CoastZ3Error, match="no such Python file"):
        registry.load_plugin(str(tmp_path / "missing.py"))


def test_solve_reports_task_planning_as_bench_counts_it(capsys):
    # coast re-grounds every rewritten set: that grounding is planning work too
    assert main(["solve", "--domain", "toy", "--problem", "0", "--method", "coast+z3",
                 "--json"]) == 0
    stats = _json(capsys)["stats"]
    assert stats["grounding_time_s"] > 0
    assert stats["task_planning_time_s"] == pytest.approx(
        stats["instantiation_time_s"] + stats["grounding_time_s"] + stats["planning_time_s"],
        abs=1e-5)
