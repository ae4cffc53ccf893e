"""Ctrl-C and SIGTERM at any moment: "interrupted", exit code 128 + signal, and no file left behind."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gpchoreo.io import interrupts
from gpchoreo.io.atomic import atomic_write


def _wait_until_catching(proc, sig, timeout=60.0):
    """Wait until the process has a handler for ``sig`` (Linux: SigCgt in /proc/PID/status)."""
    status = Path(f"/proc/{proc.pid}/status")
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        if not status.exists():
            time.sleep(0.5)   # no /proc: give the interpreter time to start
            return
        caught = next(int(line.split()[1], 16) for line in status.read_text().splitlines()
                      if line.startswith("SigCgt:"))
        if caught >> (int(sig) - 1) & 1:
            return
        time.sleep(0.02)


@pytest.fixture(scope="module")
def long_song(tmp_path_factory, data_dir):
    """A 12-minute WAV: a real 4-minute song three times over, so that no machine dances it within the delays.

    A 4-minute song was once long enough; a faster start-up made it finish inside the 1.5 s, and the signal
    then landed after the output was complete, testing nothing.
    """
    import soundfile

    from gpchoreo.io.audio import load_audio

    samples, sr = load_audio(data_dir / "songs_more/ballroom_R_7.mp3", sr=22050)
    path = tmp_path_factory.mktemp("long_song") / "long.wav"
    soundfile.write(path, np.tile(samples, 3), sr)
    return path


@pytest.mark.parametrize("sig, delay, code", [(signal.SIGTERM, 0.3, 143), (signal.SIGINT, 1.5, 130)])
def test_a_signal_mid_dance_leaves_nothing(tmp_path, long_song, sig, delay, code):
    proc = subprocess.Popen([sys.executable, "-m", "gpchoreo", "-q", "dance", str(long_song), "-o", "out.vmd"],
                            cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    _wait_until_catching(proc, sig)   # before that, the signal would kill Python the default way
    time.sleep(delay)
    assert proc.poll() is None, "the dance finished before the signal; make the test song longer"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert err.strip() == "gpchoreo: interrupted"
    assert list(tmp_path.iterdir()) == [], "a (hidden) partial file was left"


def test_a_swallowed_interrupt_still_writes_nothing(tmp_path):
    """A library callback that catches the KeyboardInterrupt (as numba's compiler does) cannot commit."""
    out = tmp_path / "x.bin"
    with interrupts.handle_signals():
        with pytest.raises(interrupts.Interrupted) as info:
            with atomic_write(out) as f:
                f.write(b"half")
                try:
                    signal.raise_signal(signal.SIGTERM)
                except KeyboardInterrupt:
                    pass  # swallowed, like "Exception ignored in ..."
                f.write(b" and the rest")
    assert info.value.exit_code == 143
    assert list(tmp_path.iterdir()) == []
    # after the block the previous handlers are back and nothing is pending
    assert signal.getsignal(signal.SIGTERM) is not interrupts._handler
    assert interrupts.received() is None
    with atomic_write(out) as f:   # outside the block, writing works again
        f.write(b"ok")
    assert out.read_bytes() == b"ok"


class _RaisesOnDelete:
    def __init__(self, exc):
        self.exc = exc

    def __del__(self):
        raise self.exc   # as from inside a ctypes callback: "unraisable", nobody can catch it


def test_an_interrupt_no_caller_can_see_prints_no_traceback(monkeypatch):
    """numba compiles through a ctypes callback; an interrupt raised there is "unraisable". It is recorded
    (the command still stops with rc 130), and Python's "Exception ignored ... Traceback" is not shown;
    other unraisable errors still reach the previous hook."""
    seen = []
    monkeypatch.setattr("sys.unraisablehook", lambda u: seen.append(type(u.exc_value).__name__))
    with interrupts.handle_signals():
        obj = _RaisesOnDelete(interrupts.Interrupted(signal.SIGINT))
        del obj
        obj = _RaisesOnDelete(ValueError("not an interrupt"))
        del obj
    assert seen == ["ValueError"]
    obj = _RaisesOnDelete(interrupts.Interrupted(signal.SIGINT))
    del obj
    assert seen == ["ValueError", "Interrupted"]   # outside the block, reported as usual


def test_after_a_signal_the_fallout_of_half_built_objects_is_quiet(monkeypatch):
    """An interrupt can leave a library object half-built (llvmlite's PassBuilder without its handle);
    its __del__ then fails with an AttributeError when it is collected. Once a signal came in, such
    errors are not shown, including for objects in a reference cycle, which are collected before the
    block ends; before any signal and after the block, unraisable errors are reported as usual."""
    seen = []
    monkeypatch.setattr("sys.unraisablehook", lambda u: seen.append(type(u.exc_value).__name__))
    with pytest.raises(interrupts.Interrupted):
        with interrupts.handle_signals():
            obj = _RaisesOnDelete(ValueError("before any signal"))
            del obj
            try:
                signal.raise_signal(signal.SIGINT)
            except KeyboardInterrupt:
                pass
            cycle = _RaisesOnDelete(AttributeError("no _as_parameter_"))
            cycle.me = cycle   # only the cyclic collector can free it
            del cycle
            obj = _RaisesOnDelete(AttributeError("no _as_parameter_"))
            del obj
            interrupts.raise_if_interrupted()
    assert seen == ["ValueError"]
    obj = _RaisesOnDelete(ValueError("after the block"))
    del obj
    assert seen == ["ValueError", "ValueError"]


_TEARDOWN_SCRIPT = """
import sys
from gpchoreo import cli

class HalfBuilt:
    def __del__(self):
        raise AttributeError("'PassBuilder' object has no attribute '_as_parameter_'")

kept = HalfBuilt()
kept.me = kept          # still referenced when the interpreter tears down
cli.main = lambda argv=None: int(sys.argv[1])
sys.exit(cli.entry())
"""


@pytest.mark.parametrize("rc, quiet", [(130, True), (143, True), (0, True), (2, False)])
def test_the_console_script_exits_quietly_after_an_interrupt_only(tmp_path, rc, quiet):
    """An object an interrupt left half-built can fail in __del__ at interpreter exit: after
    "gpchoreo: interrupted" nothing more is printed; after an error such failures are still shown. A
    command that succeeded leaves without the interpreter's teardown (cli._leave_now), so no __del__ runs."""
    script = tmp_path / "teardown.py"
    script.write_text(_TEARDOWN_SCRIPT)
    done = subprocess.run([sys.executable, str(script), str(rc)], capture_output=True, text=True, timeout=60)
    assert done.returncode == rc
    assert ("_as_parameter_" not in done.stderr) == quiet, done.stderr


_LEAVE_SCRIPT = """
import atexit, sys
from gpchoreo import cli

atexit.register(lambda: print("exit handler ran", file=sys.stderr))
def command(argv=None):
    sys.stdout.write("unflushed output")     # a pipe's buffer: lost if the streams were not flushed
    return 0
cli.main = command
sys.exit(cli.entry())
"""


def test_a_profiled_command_ends_the_ordinary_way(tmp_path):
    """A profiler writes its results after the program returns (python -m cProfile -o F -m gpchoreo ...): under
    one, a successful command does not skip the teardown, or the profile would never be written."""
    script = tmp_path / "profiled.py"
    script.write_text("import sys\nfrom gpchoreo import cli\ncli.main = lambda argv=None: 0\nsys.exit(cli.entry())\n")
    stats = tmp_path / "run.prof"
    done = subprocess.run([sys.executable, "-m", "cProfile", "-o", str(stats), str(script)], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert stats.stat().st_size > 0


def test_a_command_that_succeeded_flushes_its_output_and_runs_the_exit_handlers(tmp_path):
    script = tmp_path / "leave.py"
    script.write_text(_LEAVE_SCRIPT)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}   # else there is nothing to flush
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60, env=env)
    assert (done.returncode, done.stdout, done.stderr) == (0, "unflushed output", "exit handler ran\n")


def test_a_ctrl_c_while_the_modules_import_is_no_traceback(monkeypatch, capsys):
    """Ctrl-C in the first second, before main() handles signals, ends like any other interrupt."""
    from gpchoreo import cli

    def importing(argv=None):
        raise KeyboardInterrupt   # as from inside an import of numpy
    monkeypatch.setattr(cli, "main", importing)
    monkeypatch.setattr("sys.unraisablehook", sys.unraisablehook)   # entry() quietens it; undo after the test
    assert cli.entry() == 130
    assert capsys.readouterr().err == "gpchoreo: interrupted\n"
