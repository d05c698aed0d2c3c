"""docs/vlm.md shows the exact messages sent for one example: keep it true."""

from __future__ import annotations

import re
from pathlib import Path

from coast_z3.vlm.context import context_for
from coast_z3.vlm.prompts import render, template

DOC = Path(__file__).resolve().parents[1] / "docs" / "vlm.md"


def _blocks() -> dict[str, str]:
    text = DOC.read_text()
    return {m.group(1): m.group(2) for m in
            re.finditer(r"<!-- message: (.*?) -->\n````text\n(.*?)\n````", text, re.DOTALL)}


def test_the_documented_messages_are_the_ones_sent():
    ctx = context_for("toy", 0)
    blocks = _blocks()
    assert blocks["system"] == template("system").strip()
    assert blocks["step 1"] == render(
        "analyze", domain_pddl=ctx.domain_pddl, problem_pddl=ctx.problem_pddl,
        description=ctx.description, grasp_specification=ctx.grasp_specification)
    assert blocks["step 2"] == render("write", api=template("api").strip(),
                                      example=ctx.example_constraints)
