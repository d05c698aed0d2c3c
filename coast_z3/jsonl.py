"""JSON lines written as they happen (benchmark rows, VLM transcripts), read back.

Writers append one record per line and flush, so an interrupted run leaves at most a torn
last line; readers skip it (and blank lines) instead of failing, which is what lets a run
resume from what it already wrote. A resumed writer opens with :func:`open_for_append`,
which first cuts the torn fragment: appending onto it glued the next record to the
fragment, and that record was lost too.
"""

from __future__ import annotations

import json
import os
from typing import IO, Any

from .errors import SourceError
from .textfile import open_regular_file


def read_jsonl(path: str | os.PathLike, *, missing_ok: bool = False) -> list[dict[str, Any]]:
    """The records of ``path``; a line that is not JSON (a write cut short) is skipped. A
    missing file, or one that is not a regular file, is a :class:`SourceError`; a missing
    one gives no records with ``missing_ok``."""
    if missing_ok and not os.path.exists(path):
        return []
    records = []
    # a regular file only (a FIFO hung, /dev/zero filled memory); errors="replace": a line
    # torn inside a multi-byte character is then just not JSON
    fd = open_regular_file(path, error=SourceError, what="JSONL file")
    with open(fd, encoding="utf-8", errors="replace") as handle:
        for line in handle:
            line = line.strip()
            if not line:
                continue
            try:
                records.append(json.loads(line))
            except (json.JSONDecodeError, RecursionError):
                continue
    return records


def repair_torn_tail(path: str | os.PathLike) -> int:
    """Make ``path`` end at a line boundary: a last line without its newline is completed
    if it is a whole JSON record (only the newline was lost) and cut off otherwise (a
    record torn mid-write; the run that resumes redoes it). Returns the bytes removed."""
    try:
        handle = open(path, "rb+")  # noqa: SIM115 - closed below, seeks both ways
    except FileNotFoundError:
        return 0
    with handle:
        size = handle.seek(0, os.SEEK_END)
        if size == 0:
            return 0
        handle.seek(size - 1)
        if handle.read(1) == b"\n":
            return 0
        start = _last_line_start(handle, size)
        handle.seek(start)
        fragment = handle.read()
        try:
            json.loads(fragment)
        except (ValueError, RecursionError):
            handle.truncate(start)
            return size - start
        handle.write(b"\n")
        return 0


def _last_line_start(handle: IO[bytes], size: int) -> int:
    """The offset just after the last newline of a file not ending in one (0 if none),
    read backwards in blocks so a large file is not read whole."""
    end = size
    while end > 0:
        begin = max(0, end - 65536)
        handle.seek(begin)
        found = handle.read(end - begin).rfind(b"\n")
        if found >= 0:
            return begin + found + 1
        end = begin
    return 0


def open_for_append(path: str | os.PathLike) -> IO[str]:
    """``path`` opened to append records (created if missing), a torn last line repaired
    first (:func:`repair_torn_tail`)."""
    repair_torn_tail(path)
    return open(path, "a", encoding="utf-8")  # noqa: SIM115 - the caller closes it
