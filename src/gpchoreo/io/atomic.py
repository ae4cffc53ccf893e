"""Writing output files so that nothing is half-written and no input is overwritten."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from ..errors import ParameterError


def _umask_mode() -> int:
    """The permissions a plain ``open(path, "w")`` would give: 0o666 minus the umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def check_output_path(path, inputs=()) -> Path:
    """Refuse an output path that is an input, a directory, or in a missing/unwritable folder.

    Parameters
    ----------
    path : str or PathLike
        Where the output will go.
    inputs : iterable of str or PathLike
        Files the command reads; writing over any of them is refused.

    Returns
    -------
    Path
        ``path`` as a Path.
    """
    out = Path(path)
    if out.is_dir():
        raise ParameterError(f"{out}: output path is a directory")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise ParameterError(f"{out}: output folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ParameterError(f"{out}: output folder {parent} is not writable")
    _probe_writable(out, parent)
    for inp in inputs:
        if inp is None:
            continue
        try:
            if out.exists() and Path(inp).exists() and out.samefile(inp):
                raise ParameterError(f"{out}: refusing to overwrite an input file")
        except OSError:
            continue
        if out.resolve() == Path(inp).resolve():
            raise ParameterError(f"{out}: refusing to overwrite an input file")
    return out


def _probe_writable(out: Path, parent: Path) -> None:
    """Create and delete a temporary file in ``parent``: os.access says yes to root, and /proc lies."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".probe", dir=parent)
    except OSError as exc:
        raise ParameterError(f"{out}: cannot write in output folder {parent} ({exc.strerror})") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)


def _mkstemp(out: Path, **kw) -> tuple[int, str]:
    """tempfile.mkstemp beside ``out``, with the target (not the temporary name) in the error."""
    try:
        return tempfile.mkstemp(dir=out.parent if str(out.parent) else ".", **kw)
    except OSError as exc:
        raise ParameterError(f"{out}: cannot write in output folder {out.parent} ({exc.strerror})") from None


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb", inputs=()):
    """Open a temporary file beside ``path``; rename it onto ``path`` only on success.

    Examples
    --------
    >>> with atomic_write("dance.vmd") as f:   # doctest: +SKIP
    ...     f.write(data)
    """
    out = check_output_path(path, inputs)
    fd, tmp = _mkstemp(out, prefix=f".{out.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as f:
            yield f
        os.chmod(tmp, _umask_mode())  # mkstemp makes files owner-only
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_path(path, inputs=(), suffix: str | None = None):
    """Like :func:`atomic_write` but yields a temporary *path* for libraries that write files themselves.

    The temporary path keeps ``path``'s suffix (or ``suffix``) so format detection by extension works.
    """
    out = check_output_path(path, inputs)
    sfx = suffix if suffix is not None else out.suffix
    fd, tmp = _mkstemp(out, prefix=f".{out.stem}.", suffix=sfx)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, _umask_mode())
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
