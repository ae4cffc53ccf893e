"""Writing output files so that nothing is half-written and no input is overwritten.

A regular output is written to a temporary file beside it and renamed over it only when complete
(keeping the mode of a file it replaces). An output that already exists as a FIFO or a device
(``-o /dev/stdout``, a named pipe) is streamed into instead: renaming over it would replace the
special file with a regular one.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from pathlib import Path

from ..errors import ParameterError


def _umask_mode() -> int:
    """The permissions a plain ``open(path, "w")`` would give: 0o666 minus the umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def is_special_file(path) -> bool:
    """True for an existing FIFO, character or block device or socket (anything but a file or folder)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def _final_mode(out: Path) -> int:
    """The mode the finished output gets: that of the file it replaces, else what ``open`` would give."""
    try:
        st = os.stat(out)
    except OSError:
        return _umask_mode()
    return stat.S_IMODE(st.st_mode) if stat.S_ISREG(st.st_mode) else _umask_mode()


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
    _refuse_inputs(out, inputs)
    if is_special_file(out):
        if not os.access(out, os.W_OK):
            raise ParameterError(f"{out}: cannot write to it (permission denied)")
        return out
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise ParameterError(f"{out}: output folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ParameterError(f"{out}: output folder {parent} is not writable")
    _probe_writable(out, parent)
    return out


def _refuse_inputs(out: Path, inputs) -> None:
    """ParameterError when ``out`` is one of ``inputs``: the same path, a symlink to it or a hard link."""
    for inp in inputs:
        if inp is None:
            continue
        same = False
        try:
            same = out.exists() and Path(inp).exists() and out.samefile(inp)  # symlinks and hard links
        except OSError:
            pass
        if same or out.resolve() == Path(inp).resolve():
            raise ParameterError(f"{out}: refusing to overwrite an input file ({inp})")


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
    if is_special_file(out):
        with open(out, mode) as f:
            yield f
        return
    fd, tmp = _mkstemp(out, prefix=f".{out.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as f:
            yield f
        _commit(tmp, out)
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
    special = is_special_file(out)
    # beside the target, or (for a FIFO/device, whose folder may be /dev) in the temporary folder
    fd, tmp = _mkstemp(out, prefix=f".{out.stem}.", suffix=sfx) if not special else \
        tempfile.mkstemp(prefix="gpchoreo-", suffix=sfx)
    os.close(fd)
    try:
        yield Path(tmp)
        if special:
            _stream(tmp, out)
            os.unlink(tmp)
        else:
            _commit(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _commit(tmp: str, out: Path) -> None:
    """Rename the finished temporary file onto ``out`` (unless an interrupt came in meanwhile)."""
    from .interrupts import raise_if_interrupted

    os.chmod(tmp, _final_mode(out))  # mkstemp makes files owner-only
    raise_if_interrupted()  # a Ctrl-C swallowed by a library callback still leaves no output
    os.replace(tmp, out)


def _stream(tmp: str, out: Path) -> None:
    """Copy a finished temporary file into a FIFO or device."""
    with open(tmp, "rb") as src, open(out, "wb") as dst:
        shutil.copyfileobj(src, dst)

