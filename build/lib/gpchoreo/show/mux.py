"""ffmpeg for the previews: raw frames piped in, the song muxed in at the right offset, the finished file
given the usual mode (shared by the stick-figure video and the real-model video).

Raw RGB(A) frames are piped into the ffmpeg binary that ships with ``imageio-ffmpeg``, which encodes H.264
(and muxes the song) or a GIF.
"""

from __future__ import annotations

import contextlib
import os
import subprocess

from ..errors import GpchoreoError


def ffmpeg_exe() -> str:
    try:
        import imageio_ffmpeg
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise GpchoreoError("video output needs the imageio-ffmpeg package") from exc
    return imageio_ffmpeg.get_ffmpeg_exe()


def audio_args(audio_path, audio_start: float, duration: float):
    """ffmpeg input and filter arguments that put audio time ``audio_start`` at video time 0."""
    if audio_path is None:
        return [], []
    if audio_start >= 0:
        inp = ["-ss", f"{audio_start:.6f}", "-i", os.fspath(audio_path)]
        filt = "apad"
    else:
        # The motion starts before the song: delay the song by silence.
        ms = int(round(-audio_start * 1000.0))
        inp = ["-i", os.fspath(audio_path)]
        filt = f"adelay=delays={ms}:all=1,apad"
    out = ["-map", "0:v:0", "-map", "1:a:0", "-af", filt, "-c:a", "aac", "-b:a", "160k"]
    return inp, out


def make_readable(path) -> None:
    """Give a finished temporary output the usual file mode (mkstemp makes it owner-only)."""
    umask = os.umask(0)
    os.umask(umask)
    with contextlib.suppress(OSError):
        os.chmod(path, 0o666 & ~umask)


def last_line(text: str) -> str:
    lines = [ln.strip() for ln in (text or "").splitlines() if ln.strip()]
    return lines[-1] if lines else "no message"


def pipe_frames(cmd, frames, out_path, log_dir) -> None:
    """Run ffmpeg ``cmd`` (reading ``pipe:0``) and write each bytes-like of ``frames`` to it.

    Raises GpchoreoError naming ``out_path`` with ffmpeg's last message line when it fails; its log goes
    to a file in ``log_dir`` (a pipe could fill up and stall it).
    """
    with open(os.path.join(log_dir, "ffmpeg.log"), "w+") as err:
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=err)
        try:
            for chunk in frames:
                proc.stdin.write(chunk)
            proc.stdin.close()
            rc = proc.wait()
        except BrokenPipeError:
            rc = proc.wait()
        except BaseException:
            proc.kill()
            proc.wait()
            raise
        if rc != 0:
            err.seek(0)
            raise GpchoreoError(f"{out_path}: ffmpeg failed: {last_line(err.read())}")

