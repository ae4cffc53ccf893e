"""The one exception family of gpchoreo.

The CLI turns every :class:`GpchoreoError` into one line on stderr and exit code 2;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import os


class GpchoreoError(Exception):
    """Base class of every error gpchoreo raises on purpose."""


class InvalidFileError(GpchoreoError):
    """A file that cannot be read as what it should be.

    Parameters
    ----------
    path : str or os.PathLike
        The offending file.
    message : str
        What is wrong, e.g. ``"bone keyframe count 4000000 needs 442 MB but only 12 bytes remain"``.
    section : str, optional
        The part of the file being read (``"header"``, ``"bone keyframes"``, ...).
    offset : int, optional
        Byte offset in the file where the problem was found.
    """

    def __init__(self, path, message: str, section: str | None = None, offset: int | None = None):
        self.path = os.fspath(path) if path is not None else "<memory>"
        self.section = section
        self.offset = offset
        self.detail = message
        where = []
        if section:
            where.append(section)
        if offset is not None:
            where.append(f"byte {offset}")
        loc = f" ({', '.join(where)})" if where else ""
        super().__init__(f"{self.path}{loc}: {message}")


class ParameterError(GpchoreoError, ValueError):
    """An argument or option with a value that cannot be used."""


class NotFittedError(GpchoreoError, RuntimeError):
    """An estimator used before ``fit``."""


class NoBeatError(GpchoreoError):
    """No steady beat could be found in a song or a motion."""


class OutputError(GpchoreoError):
    """An output that could not be written (disk full, quota, read-only filesystem, ...); the earlier
    file, if any, is left as it was."""
