"""The prompt templates (``coast_z3/vlm/prompts/*.txt``) and reading code out of replies.

Templates use ``${name}`` placeholders (:class:`string.Template`); a missing value is an
error, never an empty hole in a prompt. docs/vlm.md shows the exact messages for one example.
"""

from __future__ import annotations

import re
import string
from functools import cache
from importlib import resources


@cache
def template(name: str) -> str:
    return (resources.files(__package__) / "prompts" / f"{name}.txt").read_text("utf-8")


def render(name: str, **values: object) -> str:
    """Template ``name`` with ``values`` filled in (every placeholder must be given)."""
    try:
        return string.Template(template(name)).substitute(
            {key: str(value) for key, value in values.items()}).strip()
    except KeyError as missing:
        raise ValueError(f"prompt template {name!r} needs a value for {missing}") from None


_FENCE = re.compile(r"```[ \t]*([A-Za-z0-9_+-]*)[^\n]*\n(.*?)(?:```|\Z)", re.DOTALL)


def code_blocks(text: str) -> list[tuple[str, str]]:
    """The fenced blocks of a reply as (language, body); an unclosed last fence counts (a
    reply cut off by the token limit still yields its code)."""
    return [(m.group(1).lower(), m.group(2)) for m in _FENCE.finditer(text)]


def extract_constraints_file(text: str) -> str | None:
    """The constraints file in a reply: the last fenced block that defines ``constraints``
    (Python-tagged or not), else a bare reply that does."""
    candidates = [body for language, body in code_blocks(text)
                  if language in ("", "python", "py", "python3") and "def constraints" in body]
    if candidates:
        return candidates[-1].strip() + "\n"
    if "```" not in text and "def constraints" in text:
        return text.strip() + "\n"
    return None


def extract_plan(text: str) -> str | None:
    """The plan in a reply: the last ``plan`` (or untagged, or pddl) block, else the lines
    of the reply that look like actions."""
    blocks = [body for language, body in code_blocks(text) if language in ("plan", "", "pddl")]
    if blocks:
        return blocks[-1]
    lines = [line for line in text.splitlines() if line.strip().startswith("(")]
    return "\n".join(lines) if lines else None
