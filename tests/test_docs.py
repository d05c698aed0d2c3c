"""Every ```bash and ```python block of README.md and docs/*.md runs as written.

The blocks of one file run in order in one fresh temporary folder (so a block that writes
example files serves the blocks after it); bash blocks under ``bash -euo pipefail``, python
blocks as a ``python -c`` child. A comment line right before a fence changes that:

- ``<!-- docs-test: skip REASON -->``: not run (a key, a server, minutes of benchmark); the
  reason is listed in the summary;
- ``<!-- docs-test: continue -->``: a python block that goes on from the file's previous
  python block (both run together, as a reader pastes them into one session);
- ``<!-- docs-test: constraints DOMAIN -->``: a constraints file, written out and checked
  with ``coast-z3 constraints check`` (DOMAIN a bundled TAMP domain) or, for
  ``classical:NAME``, loaded against that classical domain's example problem.

Syntax synopses (``[--flag]``, ``a|b``) are ```text blocks: they are not commands.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FILES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
MARKER = re.compile(r"<!--\s*docs-test:\s*(\w[\w-]*)\s*(.*?)\s*-->")
#: (file, kind, detail) of every block seen: the terminal summary counts them
SEEN: list[tuple[str, str, str]] = []


@dataclass(frozen=True)
class Block:
    path: Path
    line: int
    language: str
    code: str
    mark: str = ""
    detail: str = ""

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def blocks_of(path: Path) -> list[Block]:
    found: list[Block] = []
    lines = path.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        outer = re.match(r"^(````+)", lines[i])
        if outer:  # a longer fence quotes text (a prompt) that may hold fences: not code
            i += 1
            while i < len(lines) and not lines[i].startswith(outer.group(1)):
                i += 1
            i += 1
            continue
        fence = re.match(r"^```(bash|python)\s*$", lines[i])
        if not fence:
            i += 1
            continue
        start = i + 1
        end = start
        while end < len(lines) and not lines[end].startswith("```"):
            end += 1
        previous = next((lines[j] for j in range(i - 1, -1, -1) if lines[j].strip()), "")
        mark = MARKER.search(previous)
        found.append(Block(path, start, fence.group(1), "\n".join(lines[start:end]) + "\n",
                           mark.group(1) if mark else "", mark.group(2) if mark else ""))
        i = end + 1
    return found


def _env() -> dict[str, str]:
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONHASHSEED="0")
    env.pop("ANTHROPIC_API_KEY", None)
    env.pop("OPENAI_API_KEY", None)
    # the package under test, also when the suite runs from a checkout that is not installed
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return env


def _run(block: Block, code: str, cwd: Path) -> None:
    if block.language == "bash":
        cmd = ["bash", "-euo", "pipefail", "-c", code]
    else:
        cmd = [sys.executable, "-c", code]
    done = subprocess.run(cmd, cwd=cwd, env=_env(), capture_output=True, text=True,
                          timeout=300, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, (f"{block.where}: the {block.language} block failed "
                                  f"(exit {done.returncode}):\n{code}\n--- stderr:\n"
                                  f"{done.stderr[-3000:]}\n--- stdout:\n{done.stdout[-2000:]}")


def _check_constraints(block: Block, cwd: Path) -> None:
    rules = cwd / f"docs_rules_{block.line}.py"
    rules.write_text(block.code, encoding="utf-8")
    domain = block.detail or "toy"
    if domain.startswith("classical:"):
        name = domain.split(":", 1)[1]
        code = ("import sys\nfrom coast_z3.domains import classical\n"
                "from coast_z3.pddl import parse_domain, parse_problem\n"
                "from coast_z3.constraints import load_constraints\n"
                f"d = parse_domain(classical.domain_text({name!r}))\n"
                f"p = parse_problem(classical.{name}(*[classical.EXAMPLE_SIZES[{name!r}][1]]),"
                " d)\n"
                f"print(len(load_constraints({str(rules)!r}, d, p)))\n")
        _run(block, code, cwd)
    else:
        _run(Block(block.path, block.line, "bash", ""),
             f"coast-z3 constraints check {rules} --domain {domain} > /dev/null", cwd)


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_snippet_runs(path: Path, tmp_path: Path):
    pending_python = ""
    for block in blocks_of(path):
        if block.mark == "skip":
            assert block.detail, f"{block.where}: a skipped block says why"
            SEEN.append((block.where, "skipped", block.detail))
            continue
        if block.mark == "constraints":
            _check_constraints(block, tmp_path)
            SEEN.append((block.where, "ran", "constraints file"))
            continue
        assert block.mark in ("", "continue"), f"{block.where}: unknown mark {block.mark!r}"
        code = block.code
        if block.mark == "continue":
            assert block.language == "python" and pending_python, \
                f"{block.where}: 'continue' needs an earlier python block in the file"
            code = pending_python + code
        _run(block, code, tmp_path)
        if block.language == "python":
            pending_python = code
        SEEN.append((block.where, "ran", block.language))


def test_the_block_reader_sees_marks_and_fences(tmp_path: Path):
    page = tmp_path / "page.md"
    page.write_text("text\n```bash\necho hi\n```\n<!-- docs-test: skip needs a key -->\n"
                    "```python\nimport nothing\n```\n```text\ncoast-z3 a|b\n```\n"
                    "````text\n```python\nquoted\n```\n````\n")
    found = blocks_of(page)
    assert [(b.language, b.mark, b.detail) for b in found] == [
        ("bash", "", ""), ("python", "skip", "needs a key")]
