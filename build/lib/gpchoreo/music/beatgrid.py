"""BeatGrid: beat times, beat-in-bar numbers, and the bars they define.

A song's bars are what the choreography method works on, so everything downstream (segmenting a dance,
rendering a new one) takes a :class:`BeatGrid`. Tempo may change through a song: every bar has its own
start and end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GpchoreoError, InvalidFileError, ParameterError
from ..io.beats import read_beats, write_beats


def _label_at(numbers: np.ndarray, j: int, meter: int) -> int:
    """Beat number of virtual beat index ``j`` (inside or outside the grid), counting on at ``meter``."""
    n = len(numbers)
    if 0 <= j < n:
        return int(numbers[j])
    if j < 0:
        return int((numbers[0] - 1 + j) % meter) + 1
    return int((numbers[-1] - 1 + (j - n + 1)) % meter) + 1


def numbers_from_downbeats(n: int, downbeats: np.ndarray, meter: int) -> np.ndarray:
    """Beat numbers (n,) for ``n`` beats whose downbeats are at indices ``downbeats`` (sorted, non-empty).

    A beat is numbered from its bar's downbeat (1, 2, ...); beats before the first downbeat count back
    from it at the grid's meter (the commonest bar length, ties to the longer; ``meter`` with one bar line).
    The viewer page (``show/web/grid.js``) numbers edited grids by the same rule.
    """
    d = np.asarray(downbeats, dtype=np.int64)
    if d.size >= 2:
        values, counts = np.unique(np.diff(d), return_counts=True)
        meter = int(values[np.flatnonzero(counts == counts.max())[-1]])
    i = np.arange(n)
    last = np.searchsorted(d, i, side="right") - 1
    return np.where(last >= 0, i - d[np.maximum(last, 0)] + 1, (i - d[0]) % int(meter) + 1).astype(np.int64)


#: Two times closer than this (seconds) are one time: a beat "at" the playhead is from it on.
SAME_TIME_S = 1e-6


@dataclass(frozen=True, eq=False)
class BeatGrid:
    """Beats of a song with their position in the bar.

    Parameters
    ----------
    times : array_like, shape (n,)
        Beat times in seconds, finite and strictly increasing (n >= 1).
    beat_numbers : array_like of int, shape (n,)
        Position of each beat in its bar, 1 = downbeat (first beat of a bar).

    Notes
    -----
    A bar runs from one downbeat to the next. The last downbeat closes a bar only if the grid goes on for
    a full bar (``meter`` beats) after it; its end is then the beat ``meter`` beats later, or, when that
    beat is past the grid, the last beat plus the median beat period. Beats before the first downbeat
    (a pickup) belong to no bar.
    """

    times: np.ndarray
    beat_numbers: np.ndarray

    def __post_init__(self):
        t = np.asarray(self.times, dtype=np.float64).reshape(-1)
        raw = np.asarray(self.beat_numbers)
        if raw.shape != t.shape:
            raise ParameterError(f"beat grid: {t.shape[0]} times but beat_numbers has shape {raw.shape}")
        if t.size == 0:
            raise ParameterError("beat grid: no beats")
        if not np.all(np.isfinite(t)):
            raise ParameterError("beat grid: beat times must be finite (found NaN or inf)")
        if t.size > 1 and np.any(np.diff(t) <= 0):
            i = int(np.flatnonzero(np.diff(t) <= 0)[0])
            raise ParameterError(f"beat grid: beat times must increase (beat {i + 1} at {t[i + 1]:.3f} s "
                                 f"does not follow {t[i]:.3f} s)")
        rawf = raw.astype(np.float64)
        if not np.all(np.isfinite(rawf)) or np.any(rawf != np.round(rawf)):
            raise ParameterError("beat grid: beat numbers must be integers")
        b = rawf.astype(np.int64)
        if np.any(b < 1):
            raise ParameterError("beat grid: beat numbers must be >= 1 (1 = downbeat)")
        t.setflags(write=False)
        b.setflags(write=False)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "beat_numbers", b)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_bpm(cls, bpm: float, offset: float = 0.0, meter: int = 4, duration: float | None = None) -> "BeatGrid":
        """A fixed-tempo grid.

        Parameters
        ----------
        bpm : float
            Tempo in beats per minute (> 0).
        offset : float
            Time in seconds of a downbeat (normally the first one). Beats before it, down to 0 s, are
            numbered as a pickup.
        meter : int
            Beats per bar (>= 1).
        duration : float
            Song length in seconds; beats are laid in ``[0, duration]``.
        """
        if duration is None:
            raise ParameterError("a fixed --bpm grid needs the song duration")
        if not np.isfinite(bpm) or bpm <= 0:
            raise ParameterError(f"--bpm must be a positive number, got {bpm}")
        if not np.isfinite(offset):
            raise ParameterError(f"--offset must be a finite number of seconds, got {offset}")
        meter = int(meter)
        if meter < 1:
            raise ParameterError(f"--meter must be >= 1, got {meter}")
        if not np.isfinite(duration) or duration <= 0:
            raise ParameterError(f"song duration must be positive, got {duration}")
        period = 60.0 / float(bpm)
        k0 = int(np.ceil(-offset / period - 1e-9))
        k1 = int(np.floor((duration - offset) / period + 1e-9))
        if k1 < k0:
            raise ParameterError(f"no beat of a {bpm} BPM grid with offset {offset} s falls in the "
                                 f"{duration:.2f} s song")
        k = np.arange(k0, k1 + 1)
        times = offset + k * period
        numbers = (k % meter) + 1
        return cls(times, numbers)

    # ------------------------------------------------------------------ derived
    def __len__(self) -> int:
        return int(self.times.size)

    def __repr__(self) -> str:
        return (f"BeatGrid({len(self)} beats, {self.n_bars} bars, meter {self.meter}, "
                f"{self.tempo:.1f} BPM, {self.times[0]:.3f}-{self.times[-1]:.3f} s)")

    @property
    def period(self) -> float:
        """Median beat period in seconds (NaN for a single beat)."""
        if self.times.size < 2:
            return float("nan")
        return float(np.median(np.diff(self.times)))

    @property
    def tempo(self) -> float:
        """Median tempo in BPM (60 / median beat period; NaN for a single beat)."""
        return 60.0 / self.period

    @property
    def downbeat_indices(self) -> np.ndarray:
        """Indices (n_downbeats,) of the beats numbered 1."""
        return np.flatnonzero(self.beat_numbers == 1)

    @property
    def downbeats(self) -> np.ndarray:
        """Times (n_downbeats,) in seconds of the downbeats."""
        return self.times[self.downbeat_indices]

    @property
    def meter(self) -> int:
        """The typical number of beats in a bar.

        The most common length of the complete bars (downbeat to downbeat); with fewer than two
        downbeats, the highest beat number.
        """
        d = self.downbeat_indices
        if d.size >= 2:
            lengths = np.diff(d)
            values, counts = np.unique(lengths, return_counts=True)
            # ties go to the longer bar: a pickup or a cut bar is shorter than the song's meter
            best = np.flatnonzero(counts == counts.max())
            return int(values[best[-1]])
        return int(self.beat_numbers.max())

    @property
    def bar_beat_indices(self) -> np.ndarray:
        """(n_bars, 2) int: [first beat index, one past the last beat index) of each bar.

        The end index of the last bar can equal ``len(self)`` (its end was extrapolated).
        """
        d = self.downbeat_indices
        if d.size == 0:
            return np.zeros((0, 2), dtype=np.int64)
        rows = [(int(a), int(b)) for a, b in zip(d[:-1], d[1:])]
        last = int(d[-1])
        if len(self) - last >= self.meter:
            rows.append((last, last + self.meter))
        return np.asarray(rows, dtype=np.int64).reshape(-1, 2)

    @property
    def bars(self) -> np.ndarray:
        """(n_bars, 2) float: [start, end) of each bar in seconds."""
        idx = self.bar_beat_indices
        if idx.shape[0] == 0:
            return np.zeros((0, 2))
        out = np.empty(idx.shape, dtype=np.float64)
        out[:, 0] = self.times[idx[:, 0]]
        ends = idx[:, 1]
        inside = ends < len(self)
        out[inside, 1] = self.times[ends[inside]]
        if np.any(~inside):
            # the grid stops on the bar's last beat: close it one median period later
            out[~inside, 1] = self.times[-1] + self.period
        return out

    @property
    def n_bars(self) -> int:
        """Number of complete bars."""
        return int(self.bar_beat_indices.shape[0])

    def bar_beats(self, i: int) -> np.ndarray:
        """Beat times (k,) in seconds inside bar ``i`` (its downbeat first)."""
        idx = self.bar_beat_indices
        if not -idx.shape[0] <= i < idx.shape[0]:
            raise ParameterError(f"bar {i} out of range: the grid has {idx.shape[0]} bars")
        a, b = idx[i]
        return self.times[a:min(b, len(self))].copy()

    def bar_phase(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Bar index and phase in cycles [0, 1) of times ``t``.

        Parameters
        ----------
        t : array_like, shape (m,)
            Times in seconds.

        Returns
        -------
        bar : ndarray of int, shape (m,)
            Index of the bar holding each time, -1 outside every bar.
        phase : ndarray of float, shape (m,)
            Position inside the bar in cycles (linear in time within the bar), NaN outside.
        """
        t = np.asarray(t, dtype=np.float64)
        bars = self.bars
        bar = np.full(t.shape, -1, dtype=np.int64)
        phase = np.full(t.shape, np.nan)
        if bars.shape[0] == 0:
            return bar, phase
        i = np.searchsorted(bars[:, 0], t, side="right") - 1
        ok = (i >= 0) & (t < bars[np.clip(i, 0, None), 1])
        bar[ok] = i[ok]
        s, e = bars[i[ok], 0], bars[i[ok], 1]
        phase[ok] = (t[ok] - s) / (e - s)
        return bar, phase

    # ------------------------------------------------------------------ edits
    def shift_downbeat(self, k: int, start: float | None = None) -> "BeatGrid":
        """Move the bar lines ``k`` beats later (negative: earlier); the beat times stay.

        Parameters
        ----------
        k : int
            Beats to move the bar lines by.
        start : float, optional
            Only the bar lines at or after this time (seconds) move, so ``shift_downbeat(-1, 105.0)`` undoes
            a bar line that slipped one beat late at 105 s. The bar lines before it stay, the bar the seam
            falls in grows or shrinks by ``k`` beats, and every beat is numbered again from its bar's
            downbeat (the viewer's grid edits number them the same way). A start at or before the first
            beat is the whole grid. Default: the whole grid, numbered as below.

        Notes
        -----
        Without ``start``, beat ``i`` takes the number beat ``i - k`` had; numbers before the start / past the
        end of the grid are counted on at :attr:`meter`, so irregular bars inside the grid keep their lengths.
        """
        k = int(k)
        n = len(self)
        if k == 0:
            return self
        m = self.meter
        if start is None:
            new = np.array([_label_at(self.beat_numbers, i - k, m) for i in range(n)], dtype=np.int64)
            return BeatGrid(self.times, new)
        j0 = int(np.searchsorted(self.times, float(start) - SAME_TIME_S, side="left"))
        # Bar lines just outside the grid count too (numbers counted on at the meter): moved in, they
        # become the first or last bar line.
        span = range(-abs(k), n + abs(k))
        downs = [i for i in span if _label_at(self.beat_numbers, i, m) == 1]
        moved = {i + k if (i >= j0 or j0 == 0) else i for i in downs}
        kept = np.array(sorted(i for i in moved if 0 <= i < n), dtype=np.int64)
        if kept.size == 0:
            raise ParameterError(f"moving the bar lines {k} beats leaves no bar line in the grid")
        return BeatGrid(self.times, numbers_from_downbeats(n, kept, m))

    def offset(self, seconds: float) -> "BeatGrid":
        """The same grid with every beat ``seconds`` later (negative: earlier)."""
        if not np.isfinite(seconds):
            raise ParameterError(f"offset must be finite, got {seconds}")
        return BeatGrid(self.times + float(seconds), self.beat_numbers)

    def crop(self, start: float = 0.0, end: float = np.inf) -> "BeatGrid":
        """Only the beats in ``[start, end]`` seconds (numbers kept)."""
        keep = (self.times >= start) & (self.times <= end)
        if not np.any(keep):
            raise ParameterError(f"no beat between {start} s and {end} s")
        return BeatGrid(self.times[keep], self.beat_numbers[keep])

    def __eq__(self, other) -> bool:
        if not isinstance(other, BeatGrid):
            return NotImplemented
        return (len(self) == len(other) and bool(np.array_equal(self.beat_numbers, other.beat_numbers))
                and bool(np.allclose(self.times, other.times, rtol=0, atol=1e-9)))

    __hash__ = None


def read_grid(path, meter: int = 4) -> BeatGrid:
    """A :class:`BeatGrid` from a beat file (formats: :mod:`gpchoreo.io.beats`).

    The same limits hold as for a grid asked for on the command line: a tempo of
    :data:`GRID_BPM_RANGE` BPM, bars of :data:`GRID_METER_RANGE` beats, and at least one complete bar.

    Parameters
    ----------
    path : str or PathLike
    meter : int
        Beats per bar used to number a file that gives only times.

    Raises
    ------
    InvalidFileError
        The file is unreadable, malformed, or its beats do not make a danceable grid (the message names
        the file and, where one is to blame, the line).
    """
    table = read_beats(path, meter=meter)
    try:
        grid = BeatGrid(table.times, table.beat_numbers)
    except GpchoreoError as exc:
        raise InvalidFileError(path, str(exc)) from None
    _check_danceable(grid, table.lines, path)
    return grid


#: What a beat grid may hold, from a file or from --bpm / --meter: a bar of one beat would play a learned
#: 4-beat move four times too fast, and tempi outside this range leave fewer than ~4 video frames per beat
#: (or one move per minute).
GRID_BPM_RANGE = (20.0, 400.0)
GRID_METER_RANGE = (2, 12)
# No music has beats closer than this (800 BPM); such a pair is a mistake in the file.
MIN_BEAT_INTERVAL_S = 60.0 / 800.0


def _check_danceable(grid: BeatGrid, lines: np.ndarray, path) -> None:
    """InvalidFileError naming the file and line when a read grid has no bar, or tempo/meter out of range."""
    t, b = grid.times, grid.beat_numbers
    lo_bpm, hi_bpm = GRID_BPM_RANGE
    lo_m, hi_m = GRID_METER_RANGE
    if np.any(b > hi_m):
        i = int(np.flatnonzero(b > hi_m)[0])
        raise InvalidFileError(path, f"line {lines[i]}: beat number {b[i]} makes a bar of more than {hi_m} beats "
                                     f"(meters {lo_m}..{hi_m} are accepted)")
    if t.size > 1:
        gaps = np.diff(t)
        if np.any(gaps < MIN_BEAT_INTERVAL_S):
            i = int(np.flatnonzero(gaps < MIN_BEAT_INTERVAL_S)[0]) + 1
            raise InvalidFileError(path, f"line {lines[i]}: beat {1e3 * gaps[i - 1]:.0f} ms after the one "
                                         f"before (no music has beats under {1e3 * MIN_BEAT_INTERVAL_S:.0f} ms apart)")
        bpm = 60.0 / float(np.median(gaps))
        if not lo_bpm <= bpm <= hi_bpm:
            raise InvalidFileError(path, f"lines {lines[0]}-{lines[-1]}: a tempo of {bpm:.0f} BPM; beat grids of "
                                         f"{lo_bpm:g}..{hi_bpm:g} BPM are accepted")
    if grid.n_bars == 0:
        raise InvalidFileError(path, f"{t.size} beat(s) and no complete bar (downbeat to downbeat): "
                                     f"a dance needs at least one bar")
    bar_lengths = np.diff(grid.downbeat_indices)
    if np.any(bar_lengths > hi_m):
        j = int(np.flatnonzero(bar_lengths > hi_m)[0])
        i = int(grid.downbeat_indices[j])
        raise InvalidFileError(path, f"line {lines[i]}: a bar of {bar_lengths[j]} beats starts here "
                                     f"(meters {lo_m}..{hi_m} are accepted)")
    if grid.meter < lo_m:
        raise InvalidFileError(path, f"every beat is a downbeat (meter {grid.meter}); meters {lo_m}..{hi_m} "
                                     f"are accepted")


def write_grid(grid: BeatGrid, path, inputs=()) -> None:
    """Write ``grid`` as a ``time<TAB>beat_number`` file, atomically; never over one of ``inputs``."""
    write_beats(grid.times, grid.beat_numbers, path, inputs=inputs)

