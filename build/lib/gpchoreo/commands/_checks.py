"""Checks of option values that several commands share (one-line ParameterErrors naming the option)."""

from __future__ import annotations

from pathlib import Path

from ..errors import InvalidFileError, ParameterError
from ..body.motion import MAX_AUDIO_START_FRAME


def check_audio_start_frame(n: int) -> int:
    """``--audio-start-frame``: 0 .. one hour of frames (every frame before the song costs memory)."""
    if not 0 <= n <= MAX_AUDIO_START_FRAME:
        raise ParameterError(f"--audio-start-frame must be 0..{MAX_AUDIO_START_FRAME} (one hour), got {n}")
    return n


def check_seed(n: int) -> int:
    """``--seed``: a whole number NumPy's generators take."""
    if not 0 <= n < 2 ** 63:
        raise ParameterError(f"--seed must be a whole number >= 0, got {n}")
    return n


def refuse_ignored(winner: str | None, others) -> None:
    """ParameterError naming the first option of ``others`` (pairs of option and value, None when not
    given) that ``winner`` (the option that decides, or None) would make the command ignore."""
    if winner is None:
        return
    for option, value in others:
        if value is not None:
            raise ParameterError(f"{option} would be ignored: the beats come from {winner}; drop {option} "
                                 f"(or {winner})")


def check_file(path, what: str) -> Path:
    """A named input (``what``: "motion", "model", ...) that must be an existing file."""
    p = Path(path)
    if not p.exists():
        raise InvalidFileError(p, f"{what} not found")
    if not p.is_file():
        raise InvalidFileError(p, f"{what} is not a file")
    return p


def check_vmd_output(path, what: str = "an MMD motion", hint: str = "") -> None:
    """``-o``: a ``.vmd`` file or ``-`` (standard output); ``what`` names what it writes, ``hint`` what else
    the user may have meant."""
    from ..io.atomic import is_stream

    if not (str(path).lower().endswith(".vmd") or is_stream(path)):
        raise ParameterError(f"{path}: -o writes {what}; name it .vmd{hint}")
