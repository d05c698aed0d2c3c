"""JSON lines written as they happen (benchmark rows, VLM transcripts), read back.

Writers append one record per line and flush, so an interrupted run leaves at most a torn
last line; readers skip it (and blank lines) instead of failing, which is what lets a run
resume from what it already wrote.
"""

from __future__ import annotations

import json
import os
from typing import Any


def read_jsonl(path: str | os.PathLike, *, missing_ok: bool = False) -> list[dict[str, Any]]:
    """The records of ``path``; a line that is not JSON (a write cut short) is skipped. A
    missing file is an error, or no records with ``missing_ok``."""
    if missing_ok and not os.path.exists(path):
        return []
    records = []
    with open(path, encoding="utf-8") as handle:
        for line in handle:
            line = line.strip()
            if not line:
                continue
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return records
