"""Resumable JSONL writers: a torn last line (a crash mid-write) is repaired before the next
record is appended, so no record after a crash is lost or glued to a fragment."""

from __future__ import annotations

import json

import pytest

from coast_z3.jsonl import open_for_append, read_jsonl, repair_torn_tail
from coast_z3.vlm.transcript import Transcript, read_transcript

ROWS = [{"task": "a", "n": 1}, {"task": "b", "n": 2}]


def _lines(rows) -> str:
    return "".join(json.dumps(r) + "\n" for r in rows)


@pytest.mark.parametrize("fragment", [b'{"task": "c", "n"', b"{", b'{"x": "' + b"y" * 200_000,
                                      b'{"x": "caf\xc3'],  # cut inside a UTF-8 character
                         ids=["mid-record", "brace", "longer-than-a-block", "mid-character"])
def test_a_torn_last_line_is_cut_and_the_next_record_survives(tmp_path, fragment):
    path = tmp_path / "rows.jsonl"
    path.write_bytes(_lines(ROWS).encode() + fragment)
    assert read_jsonl(path) == ROWS  # the reader skips it, even cut inside a character
    with open_for_append(path) as sink:
        sink.write(json.dumps({"task": "c", "n": 3}) + "\n")
    assert read_jsonl(path) == [*ROWS, {"task": "c", "n": 3}]
    assert path.read_text(encoding="utf-8") == _lines([*ROWS, {"task": "c", "n": 3}])


def test_a_whole_record_that_lost_only_its_newline_is_kept(tmp_path):
    path = tmp_path / "rows.jsonl"
    path.write_text(_lines(ROWS[:1]) + json.dumps(ROWS[1]), encoding="utf-8")
    assert repair_torn_tail(path) == 0
    assert path.read_text(encoding="utf-8") == _lines(ROWS)


def test_a_file_that_is_one_torn_line_is_emptied(tmp_path):
    path = tmp_path / "rows.jsonl"
    path.write_bytes(b'{"task": "a"' + b"x" * 100_000)
    assert repair_torn_tail(path) == 100_012
    assert path.read_bytes() == b""


def test_clean_empty_and_missing_files_are_left_alone(tmp_path):
    path = tmp_path / "rows.jsonl"
    assert repair_torn_tail(path) == 0 and not path.exists()
    path.write_text("", encoding="utf-8")
    assert repair_torn_tail(path) == 0 and path.read_text() == ""
    path.write_text(_lines(ROWS), encoding="utf-8")
    assert repair_torn_tail(path) == 0 and read_jsonl(path) == ROWS


def test_a_resumed_transcript_appends_after_a_torn_record(tmp_path):
    path = tmp_path / "t.jsonl"
    with Transcript(path) as transcript:
        transcript.write("note", text="first")
    with open(path, "a", encoding="utf-8") as handle:  # the crash: half a record
        handle.write('{"kind": "reply", "text": "half')
    with Transcript(path) as transcript:
        transcript.write("note", text="second")
    assert [r["text"] for r in read_transcript(path)] == ["first", "second"]


def test_reading_a_fifo_or_a_device_is_a_typed_error_not_a_hang(tmp_path, capsys):
    import os

    from coast_z3.cli import main
    from coast_z3.errors import SourceError

    pipe = tmp_path / "pipe.jsonl"
    os.mkfifo(pipe)
    for path in (pipe, "/dev/zero", tmp_path):
        with pytest.raises(SourceError, match="not a regular file"):
            read_jsonl(path)
    assert main(["transcript", "show", "/dev/zero"]) == 2
    assert "not a regular file" in capsys.readouterr().err
