"""Which beat grid a song gets: a beat file, a fixed tempo, or a tracker; and the checks on that choice.

:class:`GridOptions` is what every command (and the Python API) passes down instead of command-line
arguments; :func:`grid_for_song` turns it into a :class:`~gpchoreo.music.beatgrid.BeatGrid`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from .beatgrid import GRID_BPM_RANGE as BPM_RANGE
from .beatgrid import GRID_METER_RANGE as METER_RANGE
from .beatgrid import BeatGrid, read_grid

__all__ = ["GridOptions", "grid_for_song", "METER_RANGE", "BPM_RANGE", "TRACKERS"]

TRACKERS = ("default", "dsp", "madmom")
# A first downbeat further than a day from the song's start, or a bar-line shift of more beats than a
# day of music holds, is a typing mistake; beyond these the arithmetic would also overflow.
MAX_OFFSET_S = 86400.0
MAX_DOWNBEAT_SHIFT = 10_000
#: ``--bpm-hint B`` lets the tracker look from B / HINT_SPAN to B * HINT_SPAN: a third of an octave either
#: side, so the hint fixes the metrical level (its half and double, and the 2/3 and 3/2 of ternary rhythms,
#: are outside) but not the exact tempo, and the beats are still tracked (drift, phase, bar lines)
HINT_SPAN = 2.0 ** (1.0 / 3.0)


@dataclass(frozen=True)
class GridOptions:
    """How to get a song's beat grid. The default tracks the beats of the audio.

    Parameters
    ----------
    beats : str or PathLike, optional
        A beat file (``time<TAB>beat_number``, times only, Audacity or Sonic Visualiser labels)
        instead of tracking.
    bpm : float, optional
        A fixed-tempo grid at this tempo (beats per minute) instead of tracking.
    offset : float, optional
        Time of the first downbeat of a ``bpm`` grid, in seconds (default 0).
    bpm_hint : float, optional
        Track the beats, but only at tempi within a third of an octave of this one (``HINT_SPAN``): for a
        song the tracker counts at half or double its beat. Not with ``beats`` or ``bpm``.
    meter : int, optional
        Beats per bar (default: inferred by the tracker; 4 for ``bpm`` and for a beat file of times only).
    downbeat_shift : int
        Move the bar lines this many beats later (negative: earlier).
    bar_line_shifts : tuple of (int, float)
        ``(k, seconds)`` pairs, applied in order after ``downbeat_shift``: the bar lines from that time on
        move ``k`` beats later (``--downbeat-shift K@SECONDS``; see
        :meth:`~gpchoreo.music.beatgrid.BeatGrid.shift_downbeat`).
    offbeat : bool
        The tracker's beats fall between the song's beats (a dance on them hits off the beat): move every
        tracked beat half a beat, to the half-way point to the next, and infer the bar lines on those.
        Built-in trackers only (not madmom); not with ``beats`` or ``bpm`` (a fixed grid moves with ``offset``).
    tracker : {"default", "dsp", "madmom"}
        The built-in tracker (the DSP tracker with the project's beat network), the DSP tracker alone, or
        madmom's (optional extra; its models are CC BY-NC-SA).

    Raises
    ------
    ParameterError
        On nonsense, naming the option as the command line spells it.
    """

    beats: str | os.PathLike | None = None
    bpm: float | None = None
    offset: float | None = None
    bpm_hint: float | None = None
    meter: int | None = None
    downbeat_shift: int = 0
    bar_line_shifts: tuple = ()
    tracker: str = "default"
    offbeat: bool = False

    def __post_init__(self):
        if self.meter is not None and not METER_RANGE[0] <= self.meter <= METER_RANGE[1]:
            raise ParameterError(f"--meter must be {METER_RANGE[0]}..{METER_RANGE[1]} beats per bar, "
                                 f"got {self.meter}")
        if self.beats is not None and self.bpm is not None:
            raise ParameterError("give either --beats or --bpm, not both")
        if self.bpm is not None and not (math.isfinite(self.bpm) and BPM_RANGE[0] <= self.bpm <= BPM_RANGE[1]):
            raise ParameterError(f"--bpm must be a tempo of {BPM_RANGE[0]:g}..{BPM_RANGE[1]:g} beats per "
                                 f"minute, got {self.bpm}")
        if self.bpm_hint is not None:
            if self.beats is not None or self.bpm is not None:
                raise ParameterError("--bpm-hint is a hint to the tracker: give it without --beats and --bpm")
            if not (math.isfinite(self.bpm_hint) and BPM_RANGE[0] <= self.bpm_hint <= BPM_RANGE[1]):
                raise ParameterError(f"--bpm-hint must be a tempo of {BPM_RANGE[0]:g}..{BPM_RANGE[1]:g} beats "
                                     f"per minute, got {self.bpm_hint}")
        if self.offbeat and (self.beats is not None or self.bpm is not None):
            raise ParameterError("--offbeat moves the tracker's beats: give it without --beats and --bpm "
                                 "(move a --bpm grid with --offset)")
        if self.offbeat and self.tracker == "madmom":
            raise ParameterError(f"--offbeat is for the built-in tracker, not --tracker {self.tracker}")
        if self.offset is not None and self.bpm is None:
            raise ParameterError("--offset needs --bpm")
        if self.offset is not None and not (math.isfinite(self.offset) and abs(self.offset) <= MAX_OFFSET_S):
            raise ParameterError(f"--offset must be a finite number of seconds within ±{MAX_OFFSET_S:g}, "
                                 f"got {self.offset}")
        if not -MAX_DOWNBEAT_SHIFT <= self.downbeat_shift <= MAX_DOWNBEAT_SHIFT:
            raise ParameterError(f"--downbeat-shift must be within ±{MAX_DOWNBEAT_SHIFT} beats, "
                                 f"got {self.downbeat_shift}")
        shifts = tuple(self.bar_line_shifts)
        for item in shifts:
            if not (isinstance(item, (tuple, list)) and len(item) == 2):
                raise ParameterError(f"--downbeat-shift K@SECONDS: expected (beats, seconds) pairs, got {item!r}")
            k, t = item
            if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or \
                    not -MAX_DOWNBEAT_SHIFT <= k <= MAX_DOWNBEAT_SHIFT:
                raise ParameterError(f"--downbeat-shift {k}@{t}: K must be a whole number of beats within "
                                     f"±{MAX_DOWNBEAT_SHIFT}")
            if isinstance(t, bool) or not isinstance(t, (int, float, np.number)) or \
                    not (math.isfinite(t) and 0 <= t <= MAX_OFFSET_S):
                raise ParameterError(f"--downbeat-shift {k}@{t}: SECONDS must be a time of 0..{MAX_OFFSET_S:g} s")
        object.__setattr__(self, "bar_line_shifts", tuple((int(k), float(t)) for k, t in shifts))
        if self.tracker not in TRACKERS:
            raise ParameterError(f"--tracker must be one of {', '.join(TRACKERS)}, got {self.tracker!r}")

    @property
    def bpm_range(self) -> tuple[float, float] | None:
        """The tempi (low, high) the tracker may choose from under ``bpm_hint``; None without a hint."""
        if self.bpm_hint is None:
            return None
        return float(self.bpm_hint) / HINT_SPAN, float(self.bpm_hint) * HINT_SPAN

    def fixed_grid(self, duration: float) -> BeatGrid:
        """The ``bpm`` grid over ``duration`` seconds, after ``downbeat_shift``."""
        grid = BeatGrid.from_bpm(self.bpm, self.offset or 0.0, self.meter or 4, duration)
        return self.shifted(grid)

    def shifted(self, grid: BeatGrid) -> BeatGrid:
        """``grid`` with its bar lines moved by ``downbeat_shift`` beats, then by ``bar_line_shifts``.

        A tracked grid keeps its confidence, with the bar phase counted as sure: the user placed it (and
        the tracker's other bar lines, counted from the old ones, are dropped).
        """
        if not self.downbeat_shift and not self.bar_line_shifts:
            return grid
        from dataclasses import replace

        from .tracking import attach_confidence, confidence_of

        out = grid.shift_downbeat(self.downbeat_shift)
        for k, start in self.bar_line_shifts:
            out = out.shift_downbeat(k, start)
        conf = confidence_of(grid)
        if conf is not None:
            attach_confidence(out, replace(conf, phase=1.0, downbeat_shifts=()))
        return out


def grid_for_song(song, options: GridOptions | None = None, samples=None, sr=None) -> BeatGrid:
    """The beat grid ``options`` ask for: a beat file, a fixed grid, or tracking; then the downbeat shift.

    Parameters
    ----------
    song : str or PathLike or None
        The song (decoded only when needed, unless ``samples`` are given); names it in messages.
    options : GridOptions, optional
        Default: track the beats with the built-in tracker.
    samples : ndarray, shape (n,), optional
        The song, already decoded (mono).
    sr : int, optional
        Sample rate of ``samples`` in Hz.

    Returns
    -------
    BeatGrid
    """
    from . import madmom_tracker, tempo, tracking

    opt = options or GridOptions()
    name = os.fspath(song) if song is not None else "<audio>"
    if opt.beats is not None:
        return opt.shifted(read_grid(opt.beats, meter=opt.meter or 4))
    if opt.bpm is not None:
        if samples is not None and sr:
            duration = np.asarray(samples).shape[0] / sr
        elif song is None:
            raise ParameterError("a fixed --bpm grid needs the song (for its duration)")
        else:
            from ..io.audio import load_audio

            y, rate = load_audio(song)
            duration = y.shape[0] / rate
        return opt.fixed_grid(duration)
    if samples is None:
        from ..io.audio import load_audio

        samples, sr = load_audio(song)
    if opt.tracker == "madmom":
        grid = madmom_tracker.track_beats_madmom(samples, sr, meter=opt.meter, name=name, bpm_range=opt.bpm_range)
    else:
        net = None
        if opt.tracker == "default":
            from .net_cues import default_net

            net = default_net()
        grid = tracking.track_beats(samples, sr, meter=opt.meter, name=name,
                                    bpm_range=opt.bpm_range or tempo.BPM_RANGE, offbeat=opt.offbeat, net=net)
    return opt.shifted(grid)
