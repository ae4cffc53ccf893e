"""File names: the filesystem's length limits checked up front, and names shown readably in messages.

A name may hold bytes that are not UTF-8 (Python carries them as lone surrogates, ``\\udcff``) or control
characters (a newline would split a one-line error in two); :func:`printable` shows both as escapes
(``\\xff``, ``\\n``) that say which byte it was.
"""

from __future__ import annotations

import os

from ..errors import InvalidFileError

#: Bytes in one path component (Linux, macOS and Windows filesystems alike) and in a whole path (Linux).
NAME_MAX = 255
PATH_MAX = 4096


def printable(text) -> str:
    """``text`` (a str or path) with undecodable bytes and control characters escaped, on one line.

    Examples
    --------
    >>> printable("a\\nb")
    'a\\\\nb'
    >>> printable(os.fsdecode(b"caf\\xff.wav"))
    'caf\\\\xff.wav'
    """
    s = os.fsdecode(text) if isinstance(text, (bytes, os.PathLike)) else str(text)
    if s.isprintable():
        return s
    # undecodable bytes come back as the bytes they were, then as \xNN
    s = s.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in s)


def name_too_long(path) -> str | None:
    """Why ``path`` cannot exist on the filesystem (a part over :data:`NAME_MAX` bytes, or the whole over
    :data:`PATH_MAX`), or None."""
    raw = os.fsencode(path)
    longest = max((len(part) for part in raw.split(b"/")), default=0)
    if longest > NAME_MAX:
        return f"file name too long ({longest} bytes in one part of the path; the limit is {NAME_MAX})"
    if len(raw) >= PATH_MAX:
        return f"file name too long ({len(raw)} bytes; the limit is {PATH_MAX - 1})"
    return None


def check_name_length(path) -> None:
    """InvalidFileError "file name too long" for a path no filesystem here can hold (rather than the
    "no such file" that ``os.path.exists`` would make of it, or a traceback from ``open``)."""
    why = name_too_long(path)
    if why is not None:
        raise InvalidFileError(printable(path), why)
