"""coast-z3 infer / solve with VLM methods / transcript show, offline: the scripted provider,
the replay provider, and the real anthropic SDK against the fake server on 127.0.0.1."""

from __future__ import annotations

import json

import pytest
from fake_vlm_server import FakeVLMServer, error, reply

from coast_z3.cli import main
from coast_z3.domains import toy

ANALYSIS = "b1 sits in the goal region; red cannot be placed there until b1 moves."
GOOD = f"```python\n{toy.REFERENCE_CONSTRAINTS}```"
TYPO = "```python\ndef constraints(c):\n    c.never(c.fact('on', 'red', 'goal'))\n```"


def _script(tmp_path, replies, name="script.json"):
    path = tmp_path / name
    path.write_text(json.dumps(replies))
    return str(path)


def _json(capsys):
    return json.loads(capsys.readouterr().out)


def test_infer_with_a_script_writes_the_file_transcript_and_versions(tmp_path, capsys):
    out = tmp_path / "toy_constraints.py"
    code = main(["infer", "--domain", "toy", "--problem", "0", "--provider", "scripted",
                 "--script", _script(tmp_path, [ANALYSIS, TYPO, GOOD]), "--out", str(out),
                 "--json"])
    payload = _json(capsys)
    assert code == 0 and payload["status"] == "ok"
    assert payload["constraints"] == ["goal-occupied"]
    assert out.read_text() == toy.REFERENCE_CONSTRAINTS
    assert sorted(p.name for p in (tmp_path / "toy_constraints.py.versions").iterdir()) == [
        "constraints_v1.py", "constraints_v2.py"]
    assert payload["stats"]["prompts"] == 3 and payload["stats"]["versions"] == 2
    assert main(["transcript", "show", payload["transcript"]]) == 0
    shown = capsys.readouterr().out
    assert "constraints version 1 rejected" in shown and "version 2 accepted" in shown


@pytest.mark.parametrize("provider", ["anthropic", "openai"])
def test_infer_through_the_real_sdks_sends_the_image(tmp_path, capsys, monkeypatch, provider):
    server = FakeVLMServer()
    try:
        server.outcomes = [reply(ANALYSIS), reply(GOOD)]
        monkeypatch.setenv("ANTHROPIC_API_KEY", "test-key")
        out = tmp_path / "c.py"
        url = server.url if provider == "anthropic" else server.url + "/v1"
        code = main(["infer", "--provider", provider, "--model", "vlm-test",
                     "--base-url", url, "--out", str(out), "--json"])
        assert code == 0, capsys.readouterr()
        first = server.requests[0]["body"]
        assert first["model"] == "vlm-test"
        if provider == "anthropic":
            blocks = first["messages"][0]["content"]
            assert blocks[0]["type"] == "image"
            assert blocks[0]["source"]["media_type"] == "image/png"
            assert "refinement" in first["system"]
            assert len(server.requests[1]["body"]["messages"]) == 3
        else:
            system, user = first["messages"]
            assert system["role"] == "system" and "refinement" in system["content"]
            assert user["content"][1]["image_url"]["url"].startswith("data:image/png;base64,")
            assert len(server.requests[1]["body"]["messages"]) == 4
        assert "goal-occupied" in out.read_text()
    finally:
        server.close()


def test_infer_reports_an_outage_after_the_retries(tmp_path, capsys, monkeypatch):
    server = FakeVLMServer()
    try:
        server.outcomes = [error(529, retry_after=0)] * 6
        monkeypatch.setenv("ANTHROPIC_API_KEY", "test-key")
        out = tmp_path / "c.py"
        code = main(["infer", "--base-url", server.url, "--out", str(out), "--json"])
        payload = _json(capsys)
        assert code == 1 and payload["status"] == "error"
        assert "gave up after 4 retries" in payload["reason"] and "529" in payload["reason"]
        assert not out.exists()
        kinds = [json.loads(line)["kind"] for line in
                 (tmp_path / "c.py.transcript.jsonl").read_text().splitlines()]
        assert kinds == ["start", "request", "error", "event"]  # the event: provider error
    finally:
        server.close()


def test_infer_without_a_key_is_bad_input(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("ANTHROPIC_API_KEY", raising=False)
    assert main(["infer", "--out", str(tmp_path / "c.py")]) == 2
    assert "ANTHROPIC_API_KEY" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_solve_viz_coast_with_a_vlm_then_replay_reproduces_it(tmp_path, capsys):
    transcript = tmp_path / "run.jsonl"
    code = main(["solve", "--domain", "toy", "--problem", "3", "--method", "viz-coast",
                 "--provider", "scripted", "--script", _script(tmp_path, [ANALYSIS, GOOD]),
                 "--transcript", str(transcript), "--json"])
    first = _json(capsys)
    assert code == 0 and first["status"] == "solved"
    stats = first["stats"]
    assert stats["refinement_failures"] == 0 and stats["method"] == "viz-coast"
    assert stats["vlm"]["prompts"] == 2 and "prompting_time_s" in stats
    code = main(["solve", "--domain", "toy", "--problem", "3", "--method", "viz-coast",
                 "--provider", "replay", "--replay", str(transcript), "--json"])
    again = _json(capsys)
    assert code == 0 and again["plan"] == first["plan"]


def test_solve_vlm_only_reprompts_with_feedback(tmp_path, capsys):
    replies = ["```plan\n(pick red v0)\n(place red ? goal)\n```",
               "```plan\n(pick b1 v1)\n(place b1 ? table)\n(pick red v0)\n(place red ? goal)\n```"]
    code = main(["solve", "--method", "vlm-only", "--provider", "scripted",
                 "--script", _script(tmp_path, replies), "--json"])
    payload = _json(capsys)
    assert code == 0 and payload["status"] == "solved"
    assert payload["stats"]["refinement_failures"] == 1
    assert payload["stats"]["planner_calls"] == 0 and [s[0] for s in payload["plan"]] == [
        "pick", "place", "pick", "place"]


def test_vlm_methods_need_a_provider(capsys):
    assert main(["solve", "--method", "no-feedback"]) == 2
    assert main(["solve", "--method", "incremental", "--provider", "scripted"]) == 2


@pytest.mark.parametrize("args", [["--provider", "gemini"], ["--provider", "scripted"],
                                  ["--provider", "replay"]])
def test_provider_options_are_checked(tmp_path, capsys, args):
    assert main(["infer", "--out", str(tmp_path / "c.py"), *args]) == 2
