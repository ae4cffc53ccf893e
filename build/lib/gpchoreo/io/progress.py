"""Progress bars that show on a terminal and stay quiet otherwise; status lines and warnings on stderr, 120 characters at most."""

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


#: Longest line a command writes to stderr, counting its prefix (what a user reads of a terminal line).
LINE_WIDTH = 120
#: The prefix :func:`warn` writes.
WARN_PREFIX = "gpchoreo: warning: "


def shorten(text: str, width: int) -> str:
    """``text`` cut to ``width`` characters (at least 3), its middle replaced by an ellipsis (a long file name)."""
    if len(text) <= width:
        return text
    keep = max(width - 1, 2)
    return text[: keep // 2] + "\u2026" + text[len(text) - (keep - keep // 2):]


def warn(msg: str) -> None:
    """Print a warning on stderr, even under ``--quiet``: the result is made, but the user should look."""
    print(f"{WARN_PREFIX}{_shown(msg)}", file=sys.stderr)
