"""The ``gpchoreo`` command line.

Each subcommand lives in its own module under :mod:`gpchoreo.commands` and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (called with the parsed
``args``, returning an exit code or None). Modules are discovered, so adding a command
means adding a file.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import re
import signal
import sys

from . import __version__
from .io import interrupts, progress
from .errors import GpchoreoError

#: The arguments (``dest`` names) that are file or folder names: their length is checked before any work.
PATH_ARGUMENTS = ("input", "inputs", "song", "motion", "dance", "file", "output", "plot", "style", "beats",
                  "audio", "model", "preview", "preview_model", "view", "export", "corpus", "browser", "ref",
                  "camera")
#: Errors of the system around a command (not bugs): one line, exit code 2.
_SYSTEM_ERRNOS = {"ENAMETOOLONG", "ENOSPC", "EDQUOT", "EROFS", "EFBIG", "ELOOP", "EMFILE", "ENXIO"}


class _Parser(argparse.ArgumentParser):
    """argparse, with a mistake reported in one line (the usage text is one ``--help`` away)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # `--downbeat-shift -1@105` is a value, not an unknown option: argparse only lets plain negative
        # numbers through, so K@SECONDS with a negative K is let through the same way.
        self._negative_number_matcher = re.compile(r"^-\d+$|^-\d*\.\d+$|^-\d+@\S*$")

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _command_modules(argv) -> list[str]:
    """The command modules to register: only the one ``argv`` runs, when it names one, else all of them.

    Each command's module imports what that command needs (0.2 s for all of them, of a re-training
    that computes one dance in about a second); a mistyped command or ``--help`` still lists them all.
    """
    from . import commands
    names = sorted(m.name for m in pkgutil.iter_modules(commands.__path__) if not m.name.startswith("_"))
    for arg in argv or ():
        if not arg.startswith("-"):   # the global options (-q, --version, -h) take no value
            return [arg] if arg in names else names
        if arg in ("-h", "--help"):
            break
    return names


def build_parser(argv=None) -> argparse.ArgumentParser:
    """The command line's parser; with ``argv``, only the command it runs is registered (see above)."""
    parser = _Parser(
        prog="gpchoreo",
        description="Make MikuMikuDance dances for any song (Fukayama & Goto, ACE 2014).")
    parser.add_argument("--version", action="version", version=f"gpchoreo {__version__}")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bars or status lines")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _command_modules(argv):
        importlib.import_module(f"{__package__}.commands.{name}").register(sub)
    for command in sub.choices.values():
        # `gpchoreo beats x.mp3 -q` as well as `gpchoreo -q beats x.mp3`. SUPPRESS: an absent -q here
        # must not reset a -q given before the command.
        command.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                             help="no progress bars or status lines")
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    was_quiet, progress.QUIET = progress.QUIET, bool(args.quiet)
    try:
        with interrupts.handle_signals():
            try:
                return _run(args)
            except KeyboardInterrupt as exc:   # interrupts.Interrupted, or a plain one off the main thread
                print("gpchoreo: interrupted", file=sys.stderr)
                return getattr(exc, "exit_code", 130)
    finally:
        progress.QUIET = was_quiet   # main() may be called again in one process (tests, notebooks)


def entry() -> int:
    """The console script: :func:`main`, and after an interrupt a quiet interpreter exit.

    An interrupt can leave a library object half-built (llvmlite's PassBuilder without its handle) and
    still referenced; it fails in its ``__del__`` when the interpreter tears down, and Python would print
    "Exception ignored ... Traceback" after our "gpchoreo: interrupted". The process is stopping at the
    user's request, so such errors are dropped from then on (inside :func:`main` they already are). A
    Ctrl-C that comes before :func:`main` handles signals (while the commands' modules import) ends the
    same way, without a traceback.
    """
    try:
        rc = main()
    except KeyboardInterrupt:
        # Ctrl-C before main() handles signals: while the commands' modules (numpy, librosa) import
        print("gpchoreo: interrupted", file=sys.stderr)
        rc = 128 + signal.SIGINT
    if rc in (128 + signal.SIGINT, 128 + signal.SIGTERM):
        sys.unraisablehook = lambda unraisable: None
    if rc == 0 and not _observed():
        _leave_now()
    return rc


def _observed() -> bool:
    """Whether a profiler, tracer or coverage tool watches this process: it writes its results after the
    program returns, so the process must end the ordinary way (``python -m cProfile -m gpchoreo ...``)."""
    if sys.gettrace() is not None or sys.getprofile() is not None:
        return True
    monitoring = getattr(sys, "monitoring", None)      # Python 3.12+: coverage's and profilers' newer hooks
    return monitoring is not None and any(monitoring.get_tool(i) is not None for i in range(6))


def _leave_now() -> None:
    """End a finished command without tearing the interpreter down.

    Every output is written and closed by then (:mod:`gpchoreo.io.atomic`), and pools and Dask clients are
    shut. What is left of a normal exit is freeing every module and object one by one: after scipy's
    submodules were imported that took 0.1-0.3 s, a tenth of a warm ``gpchoreo train`` and of a short
    ``gpchoreo beats``. The exit handlers still run and the standard streams are flushed; a stream closed at
    the other end (``| head``) is not an error here. Only a successful command leaves this way: an error
    or an interrupt takes the ordinary route.
    """
    import atexit
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(0)


def check_path_arguments(args) -> None:
    """InvalidFileError "file name too long" for any file argument no filesystem here can hold."""
    from .io.paths import check_name_length

    for dest in PATH_ARGUMENTS:
        value = getattr(args, dest, None)
        for v in value if isinstance(value, list) else [value]:
            if isinstance(v, str):
                check_name_length(v)


def _system_error(exc: OSError) -> bool:
    import errno

    return isinstance(exc, (FileNotFoundError, IsADirectoryError, PermissionError, NotADirectoryError)) or \
        errno.errorcode.get(exc.errno) in _SYSTEM_ERRNOS


def _run(args) -> int:
    """Run the chosen command; user mistakes become one line on stderr and exit code 2."""
    from .io.paths import printable

    try:
        check_path_arguments(args)
        rc = args.func(args)
        interrupts.raise_if_interrupted()  # a signal whose exception a library swallowed
    except GpchoreoError as exc:
        print(f"gpchoreo: error: {printable(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # `gpchoreo info X | head`: the reader left; stop quietly (and keep Python's exit flush quiet too)
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        if not _system_error(exc):
            raise
        name = printable(exc.filename) + ": " if exc.filename is not None else ""
        print(f"gpchoreo: error: {name}{printable(exc.strerror or exc)}", file=sys.stderr)
        return 2
    return int(rc or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(entry())
