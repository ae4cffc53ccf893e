"""Read and write beat annotation files.

Accepted on reading (one beat a line; blank lines and ``#`` comments skipped):

- ``time<TAB or spaces>beat_number`` — the Ballroom / madmom / gpchoreo format;
- ``time`` alone — beats are numbered 1, 2, ..., ``meter``, 1, ... from the first line;
- Audacity label exports ``start<TAB>end<TAB>label`` (label a beat number, ``bar.beat``, or text; lines
  starting with a backslash hold spectral label extents and are skipped);
- Sonic Visualiser label CSV exports ``time,label`` / ``time,duration,label`` / ``time,value,duration,label``
  (an optional header line first; labels like ``"3.2"`` mean bar 3 beat 2).

Written: ``time<TAB>beat_number`` with microsecond times.
"""

from __future__ import annotations

import os
import re
from typing import NamedTuple

import numpy as np

from .atomic import atomic_write
from ..errors import InvalidFileError

# A day of beats at 400 BPM is ~9 MB of text; a larger "beat file" is something else.
MAX_BEAT_FILE_BYTES = 32 * 2 ** 20
# Beyond this a "beat number" is no position in a bar of any meter (and would overflow int64 later).
MAX_BEAT_NUMBER = 999


class BeatTable(NamedTuple):
    """The beats of a file, as plain arrays.

    Attributes
    ----------
    times : ndarray, shape (n,), float
        Beat times in seconds, strictly increasing.
    beat_numbers : ndarray, shape (n,), int
        Position of each beat in its bar (1 = downbeat), as the file numbers them.
    lines : ndarray, shape (n,), int
        The line of the file each beat is on (from 1), for messages.
    """

    times: np.ndarray
    beat_numbers: np.ndarray
    lines: np.ndarray


_BAR_BEAT = re.compile(r"^\s*\d+\s*[.:]\s*(\d+)\s*$")


def _parse_label(label: str) -> int | None:
    """Beat number from a label: ``"2"``, ``"2.0"``, ``"3.2"`` (bar.beat) or ``"3:2"``; None otherwise."""
    s = label.strip().strip('"').strip("'").strip()
    if not s:
        return None
    try:
        v = float(s)
    except ValueError:
        v = None
    if v is not None and np.isfinite(v) and v == int(v):
        return int(v)  # "2" or "2.0"
    m = _BAR_BEAT.match(s)
    if m:
        return int(m.group(1))
    return None


def _float(s: str) -> float | None:
    try:
        v = float(s.strip().strip('"'))
    except ValueError:
        return None
    return v


def read_beats(path, meter: int = 4) -> BeatTable:
    """Read a beat file (see the module docstring for the formats).

    Parameters
    ----------
    path : str or PathLike
        The file.
    meter : int
        Beats per bar used to number a file that gives only times.

    Returns
    -------
    BeatTable
        ``(times, beat_numbers, lines)``; :func:`gpchoreo.music.beatgrid.read_grid` makes a
        :class:`BeatGrid` of them and checks tempo and meter.

    Raises
    ------
    InvalidFileError
        Missing/unreadable file, a line that is not a beat (with its line number), times that do not
        increase, or no beat at all.
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        raise InvalidFileError(path, "is a directory, not a beat file")
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_BEAT_FILE_BYTES + 1)
    except FileNotFoundError:
        raise InvalidFileError(path, "no such file") from None
    except OSError as exc:
        raise InvalidFileError(path, f"cannot read: {exc.strerror}") from None
    if len(raw) > MAX_BEAT_FILE_BYTES:
        raise InvalidFileError(path, f"over {MAX_BEAT_FILE_BYTES // 2 ** 20} MB: too large for a beat file "
                                     f"(a day of beats is under 10 MB)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InvalidFileError(path, "not a text file (not UTF-8)") from None

    times: list[float] = []
    labels: list[int | None] = []
    lines: list[int] = []
    first_data = True
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#") or s.startswith("\\"):
            continue
        if "," in s:
            fields = [x.strip() for x in s.split(",")]
        elif "\t" in s:
            fields = [x.strip() for x in s.split("\t")]
            if len(fields) > 3:  # Audacity: a label with tabs in it
                fields = fields[:2] + ["\t".join(fields[2:])]
        else:
            fields = s.split()
        t = _float(fields[0])
        if t is None:
            if first_data and re.search(r"[A-Za-z]", s):
                first_data = False  # a CSV header such as "TIME,LABEL"
                continue
            raise InvalidFileError(path, f"line {lineno}: {fields[0]!r} is not a time in seconds")
        first_data = False
        if not np.isfinite(t) or t < 0:
            raise InvalidFileError(path, f"line {lineno}: beat time {fields[0]} must be finite and >= 0")
        label = None
        if len(fields) == 2:
            v = _float(fields[1])
            if "," not in s and v is not None and not (np.isfinite(v) and v == int(v)):
                # "bar.beat" labels come from label files; here a number must be a beat number
                raise InvalidFileError(path, f"line {lineno}: beat number {fields[1]!r} is not an integer")
            label = _parse_label(fields[1])
            if label is None and fields[1].strip():
                # "time number" with a non-number: only a label file may carry text
                if _float(fields[1]) is not None:
                    raise InvalidFileError(path, f"line {lineno}: beat number {fields[1]!r} is not an integer")
        elif len(fields) >= 3:
            if "," not in s and _float(fields[1]) is None:
                raise InvalidFileError(path, f"line {lineno}: {fields[1]!r} is not a label end time")
            label = _parse_label(fields[-1])
        if label is not None and label < 1:
            raise InvalidFileError(path, f"line {lineno}: beat number {label} must be >= 1 (1 = downbeat)")
        if label is not None and label > MAX_BEAT_NUMBER:
            raise InvalidFileError(path, f"line {lineno}: beat number {label} is no position in a bar")
        if times and t <= times[-1]:
            raise InvalidFileError(path, f"line {lineno}: beat time {t} does not come after {times[-1]}")
        times.append(t)
        labels.append(label)
        lines.append(lineno)
    if not times:
        raise InvalidFileError(path, "no beats in file")

    have = [lab is not None for lab in labels]
    if all(have):
        numbers = np.asarray(labels, dtype=np.int64)
    elif not any(have):
        numbers = (np.arange(len(times)) % int(meter)) + 1
    else:
        bad = lines[have.index(False)]
        raise InvalidFileError(path, f"line {bad}: no beat number, while other lines have one")
    return BeatTable(np.asarray(times, dtype=np.float64), numbers, np.asarray(lines, dtype=np.int64))


def write_beats(times, beat_numbers, path, inputs=()) -> None:
    """Write beats as ``time<TAB>beat_number`` lines, atomically.

    Parameters
    ----------
    times : array_like, shape (n,), seconds
    beat_numbers : array_like of int, shape (n,)
    path : str or PathLike
        Output file; refused if it is one of ``inputs``.
    inputs : iterable of paths
        Files the caller read (never overwritten).
    """
    body = "".join(f"{t:.6f}\t{int(b)}\n" for t, b in zip(times, beat_numbers))
    with atomic_write(path, "w", inputs=inputs) as f:
        f.write(body)
