"""Read a user's text file (PDDL, plan, constraints) without trusting what the path names.

``Path.read_text`` reads whatever it is given to the end: ``/dev/zero`` until memory runs out,
a 300 MB file whole before a size limit can reject it, and a FIFO with no writer blocks
forever. This reader opens without blocking, accepts regular files only, checks the size
before it reads a byte, reads at most the limit, and reports bytes that are not UTF-8 at
their line and column. Every failure is the caller's typed :class:`SourceError` naming the
file, so the command line prints one line and exits 2.
"""

from __future__ import annotations

import os
import stat

from .errors import SourceError

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def read_text_file(path: str | os.PathLike, *, max_bytes: int, error: type[SourceError],
                   what: str = "file") -> str:
    """The UTF-8 text of the regular file ``path`` (a leading byte-order mark dropped), at
    most ``max_bytes`` long; anything else raises ``error`` naming the file."""
    filename = os.fspath(path)
    fd = open_regular_file(filename, error=error, what=what)
    try:
        info = os.fstat(fd)
        if info.st_size > max_bytes:
            raise error(f"the {what} is {_size(info.st_size)}, more than the limit of "
                        f"{_size(max_bytes)}", filename=filename)
        data = _read_at_most(fd, max_bytes + 1)
    except OSError as exc:
        raise error(f"cannot read the {what}: {exc.strerror}", filename=filename) from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:  # it grew while we looked
        raise error(f"the {what} is more than the limit of {_size(max_bytes)}",
                    filename=filename)
    return decode_utf8(data, filename=filename, error=error, what=what)


def open_regular_file(path: str | os.PathLike, *, error: type[SourceError],
                      what: str = "file") -> int:
    """A descriptor of ``path`` opened for reading without blocking (a FIFO with no writer
    does not hang the open), checked to be a regular file; anything else raises ``error``.
    The caller closes it."""
    filename = os.fspath(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) \
        | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(filename, flags)
    except FileNotFoundError:
        raise error(f"cannot read the {what}: no such file", filename=filename) from None
    except OSError as exc:
        raise error(f"cannot read the {what}: {exc.strerror}", filename=filename) from None
    try:
        mode = os.fstat(fd).st_mode
    except OSError as exc:
        os.close(fd)
        raise error(f"cannot read the {what}: {exc.strerror}", filename=filename) from None
    if not stat.S_ISREG(mode):
        os.close(fd)
        kind = next((name for test, name in _KINDS if test(mode)), "not a file")
        raise error(f"the {what} is {kind}, not a regular file", filename=filename)
    return fd


def _read_at_most(fd: int, limit: int) -> bytes:
    chunks: list[bytes] = []
    left = limit
    while left > 0:
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            break
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def decode_utf8(data: bytes, *, filename: str, error: type[SourceError],
                what: str = "file") -> str:
    """``data`` as UTF-8 text; the first undecodable byte is reported at its line and
    column (characters, counted from 1), which is where an editor shows it."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        start = exc.start
        line_start = data.rfind(b"\n", 0, start) + 1
        line = data.count(b"\n", 0, start) + 1
        column = len(data[line_start:start].decode("utf-8", "replace")) + 1
        raise error(f"the {what} is not UTF-8 text (byte 0x{data[start]:02x}: {exc.reason}; "
                    "a binary file?)", filename=filename, line=line, column=column) from None


def _size(count: int) -> str:
    if count >= 1_000_000:
        return f"{count / 1e6:.1f} MB"
    if count >= 1000:
        return f"{count / 1000:.0f} kB"
    return f"{count} bytes"
