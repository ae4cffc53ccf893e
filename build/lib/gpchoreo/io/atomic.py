"""Writing outputs so that nothing is half-written, no input is overwritten and no link is replaced.

An output path is resolved to what it is before anything is written:

- ``-``, ``/dev/stdout``, ``/dev/stderr``, ``/proc/self/fd/N`` (or a link to one of them): our own open
  descriptor, written through in place, whatever it is redirected to (a file gets the data at its offset).
- An existing character device, FIFO, socket or terminal (or a link to one), and anything else in /dev or
  /proc: opened and written through in place. A binary output to a terminal is refused.
- A regular file, a new name, or a link to either: written to a temporary file beside the file the path
  leads to and renamed onto it when complete (keeping the mode of a file it replaces). A link stays a link
  and its target gets the data. Nothing is renamed over a link, or created in /dev or /proc.

A write that fails (disk full, quota, read-only filesystem) raises :class:`~gpchoreo.errors.OutputError`
naming the output; the earlier file stays as it was and the temporary file is removed. Any other error inside
the caller's block (an encoder that will not start, an input that cannot be read) keeps its own message.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import shutil
import stat
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..errors import OutputError, ParameterError
from .paths import name_too_long, printable

STDOUT = "-"
#: Folders of the system's own nodes: written through in place, never created in or renamed into.
_SYSTEM_DIRS = ("/dev", "/proc", "/sys")
_OWN_FD = re.compile(r"/proc/(\d+)/(?:task/\d+/)?fd/(\d+)")
_TEMP_NAME_BYTES = 40   # of the output's name kept in a temporary name (so any legal name leaves room)
_TEMP_SUFFIX_BYTES = 16
#: What a failed write of the output says when it names no file (the kernel's write(2) and close(2) errors).
_WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO, errno.ENXIO,
                           errno.ECONNRESET})


@dataclass(frozen=True)
class _Target:
    """What an output path leads to: exactly one of ``fd``, ``stream`` and ``file`` is set."""

    shown: str                 # the name for messages
    fd: int | None = None      # one of our own descriptors (-o -, /dev/stdout, /proc/self/fd/N)
    stream: str | None = None  # an existing device, FIFO, socket or /proc node, opened in place
    file: Path | None = None   # the regular file (existing or new) written atomically


def in_system_folder(path) -> bool:
    """True for a path in /dev, /proc or /sys (resolved), where nothing new is created."""
    return _in_system_dir(os.path.realpath(path))


def temp_prefix(out) -> str:
    """A short prefix for a temporary file or folder beside ``out`` (so every legal name leaves room)."""
    return _temp_affixes(Path(out), "")[0]


def _in_system_dir(path: str) -> bool:
    if path == "/dev/shm" or path.startswith("/dev/shm/"):   # a plain tmpfs for files
        return False
    return any(path == d or path.startswith(d + "/") for d in _SYSTEM_DIRS)


def _own_fd(path: str) -> int | None:
    m = _OWN_FD.fullmatch(path)
    return int(m.group(2)) if m and int(m.group(1)) == os.getpid() else None


def _resolve(path) -> _Target:
    """Follow ``path``'s links one at a time (not with ``os.stat``, which would see through /proc's magic
    links to the file behind a descriptor and lose the descriptor)."""
    if os.fspath(path) == STDOUT:
        return _Target("standard output", fd=1)
    shown = printable(path)
    why = name_too_long(path)
    if why is not None:
        raise ParameterError(f"{shown}: {why}")
    p = os.path.abspath(os.fspath(path))
    for _ in range(40):
        head, name = os.path.split(p)
        p = os.path.join(os.path.realpath(head), name)
        fd = _own_fd(p)
        if fd is not None:
            return _Target(shown, fd=fd)
        try:
            st = os.lstat(p)
        except FileNotFoundError:
            if _in_system_dir(p):
                raise ParameterError(f"{shown}: cannot write in output folder {printable(os.path.dirname(p))} "
                                     f"(a system folder: no new files are made there)") from None
            return _Target(shown, file=Path(p))
        except OSError as exc:
            raise ParameterError(f"{shown}: {exc.strerror}") from None
        if stat.S_ISLNK(st.st_mode) and not p.startswith("/proc/"):
            p = os.path.normpath(os.path.join(os.path.dirname(p), os.readlink(p)))
            continue
        if stat.S_ISDIR(os.stat(p).st_mode if stat.S_ISLNK(st.st_mode) else st.st_mode):
            raise ParameterError(f"{shown}: output path is a directory")
        if stat.S_ISLNK(st.st_mode) or not stat.S_ISREG(st.st_mode) or _in_system_dir(p):
            return _Target(shown, stream=p)   # a /proc link of another process, a device, a FIFO, ...
        return _Target(shown, file=Path(p))
    raise ParameterError(f"{shown}: too many levels of links")


def is_stream(path) -> bool:
    """True when ``path`` is written through in place (standard output, a device, a FIFO, ...), not
    replaced by a new file."""
    try:
        return _resolve(path).file is None
    except ParameterError:
        return False


def writes_to_stdout(*paths) -> bool:
    """True when one of ``paths`` (None for no output) ends up on standard output: then a command's
    summary goes to standard error instead."""
    for p in paths:
        if p is None:
            continue
        try:
            t = _resolve(p)
        except ParameterError:
            continue
        if t.fd == 1:
            return True
        if t.stream is not None:
            with contextlib.suppress(OSError, ValueError):
                if os.path.samestat(os.stat(t.stream), os.fstat(1)):
                    return True
    return False


def summary_file(*outputs):
    """Where a command prints its summary: standard error when an output goes to standard output."""
    return sys.stderr if writes_to_stdout(*outputs) else sys.stdout


def _identity(t: _Target):
    """What two paths must share to be the same output: a descriptor, a device/inode, or a path."""
    if t.fd is not None:
        with contextlib.suppress(OSError):
            st = os.fstat(t.fd)
            return st.st_dev, st.st_ino
        return "fd", t.fd
    with contextlib.suppress(OSError):
        st = os.stat(t.stream or t.file)
        return st.st_dev, st.st_ino
    return os.fspath(t.file)


def check_distinct_outputs(named) -> None:
    """ParameterError when two outputs of one command lead to the same file (``-o p.png --plot p.png``):
    the second would overwrite the first.

    Parameters
    ----------
    named : iterable of (str, path or None)
        The option that names each output (for the message) and its path; None for an output not asked for.
    """
    seen = {}
    for option, path in named:
        if path is None or os.fspath(path) == os.devnull:   # /dev/null twice loses nothing
            continue
        key = _identity(_resolve(path))
        if key in seen:
            raise ParameterError(f"{seen[key]} and {option} name the same file ({printable(path)}); "
                                 f"give each output its own name")
        seen[key] = option


def _umask_mode() -> int:
    """The permissions a plain ``open(path, "w")`` would give: 0o666 minus the umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _final_mode(out: Path) -> int:
    """The mode the finished output gets: that of the file it replaces, else what ``open`` would give."""
    try:
        st = os.stat(out)
    except OSError:
        return _umask_mode()
    return stat.S_IMODE(st.st_mode) if stat.S_ISREG(st.st_mode) else _umask_mode()


def _is_terminal(t: _Target) -> bool:
    if t.fd is not None:
        return os.isatty(t.fd)
    try:
        if not stat.S_ISCHR(os.stat(t.stream).st_mode):
            return False
        fd = os.open(t.stream, os.O_WRONLY | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError:
        return False
    try:
        return os.isatty(fd)
    finally:
        os.close(fd)


def _check(path, inputs, binary: bool) -> _Target:
    t = _resolve(path)
    if t.file is None:
        if t.fd is not None:
            try:
                import fcntl
                writable = (fcntl.fcntl(t.fd, fcntl.F_GETFL) & os.O_ACCMODE) in (os.O_WRONLY, os.O_RDWR)
            except OSError:
                raise ParameterError(f"{t.shown}: no such open file (descriptor {t.fd})") from None
            if not writable:
                raise ParameterError(f"{t.shown}: is open for reading only (descriptor {t.fd})")
        elif not os.access(t.stream, os.W_OK):
            raise ParameterError(f"{t.shown}: cannot write to it (permission denied)")
        if binary and _is_terminal(t):
            raise ParameterError(f"{t.shown}: refusing to write binary data to a terminal "
                                 f"(redirect it: > FILE, or name a file)")
        return t
    _refuse_inputs(Path(path), t.file, inputs)
    parent = t.file.parent
    if not parent.is_dir():
        raise ParameterError(f"{t.shown}: output folder {printable(parent)} does not exist")
    if not os.access(parent, os.W_OK):
        why = "Read-only file system" if os.statvfs(parent).f_flag & os.ST_RDONLY else "Permission denied"
        raise ParameterError(f"{t.shown}: output folder {printable(parent)} is not writable ({why})")
    _probe_writable(t, parent)
    return t


def check_output_path(path, inputs=(), binary: bool = False) -> Path:
    """Refuse an output path that is an input, a directory, in a missing/unwritable folder, too long a
    name, or (``binary``) a terminal. ``-`` is standard output.

    Parameters
    ----------
    path : str or PathLike
        Where the output will go.
    inputs : iterable of str or PathLike
        Files the command reads; writing over any of them is refused.
    binary : bool
        The output is binary: refused when it would go to a terminal.

    Returns
    -------
    Path
        ``path`` as a Path.
    """
    _check(path, inputs, binary)
    return Path(path)


def _refuse_inputs(out: Path, target: Path, inputs) -> None:
    """ParameterError when ``out`` is one of ``inputs``: the same path, a symlink to it or a hard link."""
    for inp in inputs:
        if inp is None or os.fspath(inp) == STDOUT:
            continue
        same = False
        try:
            same = target.exists() and Path(inp).exists() and target.samefile(inp)  # symlinks and hard links
        except OSError:
            pass
        if same or target == Path(inp).resolve():
            raise ParameterError(f"{printable(out)}: refusing to overwrite an input file ({printable(inp)})")


def _temp_affixes(out: Path, suffix: str | None = None) -> tuple[str, str]:
    """A short prefix and suffix for a temporary file beside ``out``: its name's start (whole characters,
    at most 40 bytes) and its suffix (if short), so that every legal output name leaves room."""
    raw = os.fsencode(out.name)[:_TEMP_NAME_BYTES]
    stem = raw.decode("utf-8", "ignore") if os.fsdecode(raw) != out.name else out.name
    sfx = out.suffix if suffix is None else suffix
    if len(os.fsencode(sfx)) > _TEMP_SUFFIX_BYTES:
        sfx = ""
    return f".{stem}.", sfx


def _probe_writable(t: _Target, parent: Path) -> None:
    """Create and delete a temporary file in ``parent``: os.access says yes to root, and /proc lies."""
    prefix, _ = _temp_affixes(t.file)
    try:
        fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".probe", dir=parent)
    except OSError as exc:
        raise ParameterError(f"{t.shown}: cannot write in output folder {printable(parent)} "
                             f"({exc.strerror})") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)


def _mkstemp(t: _Target, suffix: str | None) -> tuple[int, str]:
    """tempfile.mkstemp beside the target, with the target (not the temporary name) in the error."""
    prefix, sfx = _temp_affixes(t.file, suffix)
    try:
        return tempfile.mkstemp(dir=t.file.parent, prefix=prefix, suffix=sfx)
    except OSError as exc:
        raise ParameterError(f"{t.shown}: cannot write in output folder {printable(t.file.parent)} "
                             f"({exc.strerror})") from None


def _write_error(t: _Target, exc: OSError) -> OutputError:
    return OutputError(f"{t.shown}: cannot write it: {exc.strerror or exc}")


class _Failures:
    """Turn a failed write (disk full, quota, read-only, ...) into one OutputError naming the output, and
    remove the temporary file on any failure. A reader that left (BrokenPipeError) stays what it is.

    An OSError of our own opening, closing or renaming is the output's. One raised inside the caller's block
    (entered with :meth:`block`) is the output's only when it names the temporary file or the output, or names
    no file and says what a failed write says (:data:`_WRITE_ERRNOS`); any other (an ffmpeg that will not
    start, an input that cannot be read) keeps its own message.
    """

    def __init__(self, t: _Target, tmp: str | None = None):
        self.t, self.tmp = t, tmp
        self._from_block = None

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb) -> bool:
        if exc is None:
            return False
        if self.tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(self.tmp)
        if isinstance(exc, OSError) and not isinstance(exc, BrokenPipeError) and \
                (exc is not self._from_block or self._names_output(exc)):
            raise _write_error(self.t, exc) from None
        return False

    @contextlib.contextmanager
    def block(self):
        """Around the caller's block: remember what it raised."""
        try:
            yield
        except OSError as exc:
            self._from_block = exc
            raise

    def _names_output(self, exc: OSError) -> bool:
        if exc.filename is None:
            return exc.errno in _WRITE_ERRNOS
        ours = {os.fspath(p) for p in (self.tmp, self.t.file, self.t.stream) if p is not None}
        return str(exc.filename) in ours


def _open_in_place(t: _Target, mode: str):
    """A file object on the stream: a duplicate of our own descriptor, or the device/FIFO opened."""
    if t.fd is not None:
        if t.fd in (1, 2):
            (sys.stdout if t.fd == 1 else sys.stderr).flush()   # what was printed comes first
        return os.fdopen(os.dup(t.fd), mode)
    if stat.S_ISSOCK(os.stat(t.stream).st_mode):   # open() cannot: connect to the listener
        import socket

        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.connect(t.stream)
            return sock.makefile(mode)
        finally:
            sock.close()   # the file object keeps the connection until it is closed
    return open(t.stream, mode)


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb", inputs=()):
    """Open a temporary file beside ``path``'s file; rename it onto that file only on success.

    A stream (see the module's description) is written through instead.

    Examples
    --------
    >>> with atomic_write("dance.vmd") as f:   # doctest: +SKIP
    ...     f.write(data)
    """
    t = _check(path, inputs, binary="b" in mode)
    if t.file is None:
        with _Failures(t) as failures:
            with _open_in_place(t, mode) as f, failures.block():
                yield f
        return
    fd, tmp = _mkstemp(t, ".tmp")
    with _Failures(t, tmp) as failures:
        with os.fdopen(fd, mode) as f, failures.block():
            yield f
        _commit(tmp, t.file)


@contextlib.contextmanager
def atomic_path(path, inputs=(), suffix: str | None = None):
    """Like :func:`atomic_write` but yields a temporary *path* for libraries that write files themselves.

    The temporary path keeps ``path``'s suffix (or ``suffix``) so format detection by extension works. The
    output is taken as binary (refused on a terminal).
    """
    t = _check(path, inputs, binary=True)
    if t.file is None:   # beside the target is /dev or /proc: the temporary folder, then copied in
        sfx = _temp_affixes(Path(t.stream or "out"), suffix)[1] if suffix is None else suffix
        fd, tmp = tempfile.mkstemp(prefix="gpchoreo-", suffix=sfx)
    else:
        fd, tmp = _mkstemp(t, suffix)
    os.close(fd)
    with _Failures(t, tmp) as failures:
        with failures.block():
            yield Path(tmp)
        if t.file is None:
            with open(tmp, "rb") as src, _open_in_place(t, "wb") as dst:
                shutil.copyfileobj(src, dst)
            os.unlink(tmp)
        else:
            _commit(tmp, t.file)


def _commit(tmp: str, out: Path) -> None:
    """Rename the finished temporary file onto ``out`` (unless an interrupt came in meanwhile)."""
    from .interrupts import raise_if_interrupted

    os.chmod(tmp, _final_mode(out))  # mkstemp makes files owner-only
    raise_if_interrupted()  # a Ctrl-C swallowed by a library callback still leaves no output
    os.replace(tmp, out)
