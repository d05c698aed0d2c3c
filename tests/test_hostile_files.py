"""Files that are not what their name says: binary bytes, invalid UTF-8, /dev/zero, FIFOs,
directories and files far over the size limit. Each is refused by the one reader every
command uses (:mod:`coast_z3.textfile`) before anything large is read, with the file named."""

from __future__ import annotations

import os
import zlib
from pathlib import Path

import pytest
from cli_check import assert_clean_failure, run_cli

from coast_z3.constraints.loader import load_constraints
from coast_z3.constraints.policy import MAX_SOURCE_BYTES
from coast_z3.domains import classical
from coast_z3.errors import ConstraintError, PDDLSyntaxError, PlanFormatError, SourceError
from coast_z3.pddl import load_domain, parse_domain
from coast_z3.textfile import read_text_file

GRIPPER = Path(classical.domain_path("gripper"))


def _png_like(size: int = 4096) -> bytes:
    """Binary bytes as a real image file starts: a PNG signature, then compressed data."""
    return b"\x89PNG\r\n\x1a\n" + zlib.compress(os.urandom(size))


def _special(kind: str, tmp_path) -> str:
    if kind == "fifo":
        path = tmp_path / "pipe"
        os.mkfifo(path)  # no writer: a blocking open would wait forever
        return str(path)
    if kind == "directory":
        return str(tmp_path)
    return "/dev/zero"  # endless bytes: reading it whole ran out of memory


@pytest.mark.parametrize("kind, said", [("fifo", "FIFO"), ("directory", "a directory"),
                                        ("device", "character device")])
@pytest.mark.parametrize("error", [PDDLSyntaxError, PlanFormatError, ConstraintError])
def test_special_files_are_refused_by_kind_without_blocking(kind, said, error, tmp_path):
    path = _special(kind, tmp_path)
    with pytest.raises(error, match=said) as info:
        read_text_file(path, max_bytes=1000, error=error)
    assert info.value.filename == path


def test_a_file_over_the_limit_is_refused_before_it_is_read(tmp_path):
    big = tmp_path / "big.py"
    with open(big, "wb") as handle:  # sparse: 300 MB on paper, nothing on disk
        handle.truncate(300_000_000)
    with pytest.raises(ConstraintError, match="300.0 MB, more than the limit of 256 kB"):
        load_constraints(big, parse_domain(GRIPPER.read_text()), trusted=False)
    exact = tmp_path / "exact.txt"
    exact.write_bytes(b"x" * 1000)
    assert len(read_text_file(exact, max_bytes=1000, error=SourceError)) == 1000
    with pytest.raises(SourceError, match="more than the limit"):
        read_text_file(exact, max_bytes=999, error=SourceError)


@pytest.mark.parametrize("prefix, line, column", [(b"", 1, 1), (b"(define\n  (d\xc3\xa9", 2, 6),
                                                  (b";\n;\n\n   abc", 4, 7)])
def test_invalid_utf8_is_reported_at_its_line_and_column(prefix, line, column, tmp_path):
    path = tmp_path / "bad.pddl"
    path.write_bytes(prefix + b"\xff\xfe rest")
    with pytest.raises(PDDLSyntaxError, match="not UTF-8 text") as info:
        load_domain(path)
    assert (info.value.line, info.value.column) == (line, column)


def test_a_byte_order_mark_is_not_part_of_the_text(tmp_path):
    path = tmp_path / "bom.pddl"
    path.write_bytes(b"\xef\xbb\xbf" + GRIPPER.read_bytes())
    assert load_domain(path).name == "gripper"


# ----------------------------------------------------------------------------- command line


def test_binary_plan_file_through_validate(tmp_path):
    plan = tmp_path / "plan.png"
    plan.write_bytes(_png_like())
    problem = tmp_path / "p.pddl"
    problem.write_text(classical.gripper(2, 0))
    result = run_cli("validate", str(GRIPPER), str(problem), str(plan))
    assert "not UTF-8 text" in assert_clean_failure(result, plan)


def test_fifo_domain_through_plan(tmp_path):
    pipe = _special("fifo", tmp_path)
    result = run_cli("plan", pipe, pipe, timeout=30)
    assert "FIFO" in assert_clean_failure(result, pipe, located=False)


@pytest.mark.parametrize("kind", [pytest.param("device", marks=pytest.mark.slow),
                                  pytest.param("big", marks=pytest.mark.slow), "binary"])
def test_hostile_constraints_files_through_check(kind, tmp_path):
    path = tmp_path / "c.py"
    if kind == "device":
        path = "/dev/zero"
    elif kind == "big":
        with open(path, "wb") as handle:
            handle.truncate(300_000_000)
    else:
        path.write_bytes(b'"""doc"""\ndef constraints(c):\n    c.forbid(\xff)\n')
    result = run_cli("constraints", "check", str(path), timeout=30)
    message = assert_clean_failure(result, path, located=kind == "binary")
    if kind == "binary":
        assert f"{path}:3:14: " in message
    assert str(MAX_SOURCE_BYTES // 1000) in message if kind == "big" else True
