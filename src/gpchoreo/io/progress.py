"""Progress bars that show on a terminal and stay quiet otherwise."""

from __future__ import annotations

import sys

from tqdm import tqdm

#: Set by the CLI's ``--quiet``.
QUIET = False


def progress(iterable=None, total=None, desc: str = "", quiet: bool | None = None, unit: str = "it"):
    """A tqdm progress bar, disabled under ``--quiet`` or when stderr is not a terminal."""
    q = QUIET if quiet is None else quiet
    disable = q or not sys.stderr.isatty()
    return tqdm(iterable, total=total, desc=desc, disable=disable, unit=unit, leave=False)


def _shown(msg: str) -> str:
    """``msg`` with the file names in it readable: undecodable bytes and control characters escaped."""
    from .paths import printable

    return "\n".join(printable(line) for line in str(msg).split("\n"))


def info(msg: str, quiet: bool | None = None) -> None:
    """Print a status line on stderr unless quiet."""
    if not (QUIET if quiet is None else quiet):
        print(_shown(msg), file=sys.stderr)


def warn(msg: str) -> None:
    """Print a warning on stderr, even under ``--quiet``: the result is made, but the user should look."""
    print(f"gpchoreo: warning: {_shown(msg)}", file=sys.stderr)
