"""Ctrl-C and SIGTERM: stop with "interrupted", exit code 128 + signal, and no output file.

The handler both raises (so that ``atomic_write`` removes its temporary file on the way out) and
records the signal, because a library callback may swallow the exception (numba's compiler reports
a KeyboardInterrupt raised inside it as "Exception ignored" and carries on). Outputs are committed
only after :func:`raise_if_interrupted`, so a swallowed interrupt still leaves no output behind.
"""

from __future__ import annotations

import contextlib
import gc
import signal
import sys
import threading

__all__ = ["Interrupted", "handle_signals", "raise_if_interrupted", "received", "acknowledge"]

_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_received: int | None = None


class Interrupted(KeyboardInterrupt):
    """The user (SIGINT) or the system (SIGTERM) asked the command to stop."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)

    @property
    def exit_code(self) -> int:
        """The shell's convention: 128 + the signal number (130 for Ctrl-C, 143 for SIGTERM)."""
        return 128 + self.signum


def _handler(signum, frame):
    global _received
    _received = signum
    raise Interrupted(signum)


def received() -> int | None:
    """The signal received since :func:`handle_signals` began, or None."""
    return _received


def raise_if_interrupted() -> None:
    """Raise :class:`Interrupted` if a signal came in, even if its exception was swallowed."""
    if _received is not None:
        raise Interrupted(_received)


def acknowledge() -> None:
    """Forget the signal received: for code where Ctrl-C is the normal way to finish (a server)."""
    global _received
    _received = None


@contextlib.contextmanager
def handle_signals():
    """Turn SIGINT and SIGTERM into :class:`Interrupted` while the block runs (main thread only)."""
    global _received
    _received = None
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    # A signal the parent set to be ignored (nohup, a shell's background job) stays ignored.
    previous = {s: signal.signal(s, _handler) for s in _SIGNALS if signal.getsignal(s) is not signal.SIG_IGN}
    hook = sys.unraisablehook

    def quiet_interrupts(unraisable):
        # An interrupt raised inside a callback that cannot pass it on (numba/llvmlite's ctypes callback
        # while it compiles) is already recorded; Python's "Exception ignored ... Traceback" would only
        # put a traceback on the user's screen. After a signal, any other unraisable error is its fallout:
        # an object the interrupt left half-built (llvmlite's PassBuilder without its handle) fails in
        # its __del__ when it is collected. The command is stopping anyway; keep those quiet too.
        if not isinstance(unraisable.exc_value, Interrupted) and _received is None:
            hook(unraisable)

    sys.unraisablehook = quiet_interrupts
    try:
        yield
    finally:
        if _received is not None:
            # Collect the interrupt's half-built objects now, while their errors are still kept quiet,
            # rather than at interpreter exit under the previous hook.
            gc.collect()
        sys.unraisablehook = hook
        for s, h in previous.items():
            signal.signal(s, h)
        _received = None  # handled (or reported) by now; library calls after the block start clean
