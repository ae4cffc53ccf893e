"""How sure the beat tracker is of a grid, in numbers a user can read.

Three parts, each in [0, 1]: *tempo* (how far the song's beat periodicity stands above that of noise of
the same length), *meter* (how clearly the accent and harmony cues group by 3 or by 4) and *bar phase*
(how clearly one beat of the bar carries the most accent). ``overall`` is their geometric mean. A fourth,
*level* (whether the beat is counted at the right metrical level, not at half or double speed, nor at 2/3
of a faster beat), is kept apart from it. A grid is *doubtful* (``gpchoreo dance`` warns) when the overall is below
:data:`DOUBTFUL_BELOW`, when the tempo or the meter is below :data:`WEAK_PART`, when the bar phase is below
:data:`PHASE_WEAK`, or when the level is below :data:`LEVEL_WEAK`; the warning names the fix with its
numbers where the tracker has them (the other level's tempo for ``--bpm-hint``, the other bar lines, best
first, for ``--downbeat-shift``). Beats in
stretches where the tracked beats carry no more onset than the music around them are marked *unsure*
(``gpchoreo beats --plot`` shades them).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

import numpy as np

from ..io.progress import LINE_WIDTH, WARN_PREFIX, shorten

#: below this overall confidence (or the tempo or meter below ``WEAK_PART``, or the bar phase below
#: ``PHASE_WEAK``) the grid is called doubtful
DOUBTFUL_BELOW = 0.5
WEAK_PART = 0.25
#: The bar phase is doubtful below even odds, not only below ``WEAK_PART``. It is the part that goes wrong
#: most often on music unlike the tuning songs, and alone: on the soundtracks of fresh part A
#: (``benchmarks/fresh.py``), 10 of 24 songs whose beats are madmom's have the bar lines elsewhere, and every
#: one of them had an overall confidence of 0.6 or more and a bar phase of 0.25 or more, so none was warned.
#: With a phase below 0.5 (a lead of the best beat-1 candidate under 0.35 z units, ``PHASE_SCALE``), 5 of
#: those 10 are warned and none of the 14 whose bar lines are madmom's is newly warned; 8 fresh-A songs are
#: newly warned, every one wrong against madmom (bar lines, beats or tempo). The cost: 2 of the 14 TUNE songs,
#: right but with a small lead (the cha-cha C_2 0.41, the tango T_5 0.31). Thresholds 0.25 / 0.35 / 0.5 / 0.6
#: warn on 0 / 3 / 5 / 5 of the 10 and on 1 / 1 / 1 / 2 of the 14 (the 1: chipdisko, phase 0.20); on their
#: 30-s excerpts on 5 / 7 / 11 / 12 of 26 wrong and 2 / 5 / 6 / 7 of 30 right; on TUNE excerpts 1 / 2 / 3 / 4
#: of 43, all right (``git show 0128e36:benchmarks/phase_study.py``, run with ``CACHE --warn``).
PHASE_WEAK = 0.5
#: tempo steadiness: z = comb autocorrelation x sqrt(frames); noise of any length gives z of about 1,
#: the quietest-beat music on the TUNE part about 5, a clear beat 10 or more
Z_REFUSE = 2.5
Z_SURE = 8.0
#: The metrical level: confidence grows linearly with the distance of the level check's ratio
#: (``tempo._metrical_level``) from its threshold (``tempo.SUBDIVISION``), full at ``LEVEL_BAND``.
#: Below ``LEVEL_WEAK`` (the ratio within 0.15 of the threshold) the grid is doubtful and the warning names
#: the other level's tempo. Chosen on fresh part A (``benchmarks/studies/hints.py a``): of its 10 songs at
#: another level than madmom's, 5 have no other level weighed at all and 3 are far from the threshold; the
#: band warns 2 of them (airship_2, voc-night, both naming madmom's tempo), 2 songs wrong otherwise, and
#: 1 right song (jewels, whose ratio sits on the threshold: a coin flip, honestly reported). TUNE's songs
#: are all 0.47 or more away (confidence 1).
#: The dotted check (``tempo._dotted_figure``) is mapped onto the same scale by :func:`dotted_confidence`:
#: doubtful above its threshold, where the warning names the 3/2 of the tempo.
LEVEL_BAND = 0.3
LEVEL_WEAK = 0.5
METER_SCALE = 2.0   # |sum of weighted log F ratios| giving 63 % meter confidence
PHASE_SCALE = 0.5   # z units of phase-score lead giving 63 % phase confidence
#: The same for the default tracker, whose bar-phase cue adds the beat network's downbeat evidence at weight
#: ``net_cues.DOWNBEAT_WEIGHT`` (3 z units): the lead grows with it, so at 0.5 the warning went quiet (fresh
#: part A, tuned on: 13 of 31 wrong songs warned, 1 of 20 right). Chosen on part A: 1.0 / 1.5 / 2.0 / 3.0
#: warn on 13 / 14 / 16 / 19 of the 31 wrong and 1 / 2 / 3 / 7 of the 20 right; 2.0 is the DSP tracker's
#: balance at 0.5 (19 of 35 and 3 of 16).
PHASE_SCALE_NET = 2.0
UNSURE_WINDOW = 8   # beats per local check
UNSURE_RATIO = 1.15  # a window whose beats carry less than this times the mean onset is unsure


def tempo_confidence(z: float) -> float:
    """Steadiness ``z`` of the tempo (see :data:`Z_REFUSE`) mapped to [0, 1]."""
    return float(np.clip((z - Z_REFUSE) / (Z_SURE - Z_REFUSE), 0.0, 1.0))


def level_confidence(divided: float | None, threshold: float) -> float:
    """Confidence in [0, 1] of the metrical level from the level check's ratio ``divided`` (None: no other
    level was weighed, 1) and the ``threshold`` it was compared with."""
    if divided is None or not np.isfinite(divided):
        return 1.0
    return float(min(1.0, abs(divided - threshold) / LEVEL_BAND))


def dotted_confidence(thirds: float | None, threshold: float) -> float:
    """Confidence in [0, 1] of the metrical level from the dotted check's figure ``thirds``
    (:func:`~gpchoreo.music.tempo._dotted_figure`; None: not weighed, 1): ``LEVEL_WEAK`` at the
    ``threshold``, falling linearly to 0 half a ``LEVEL_BAND`` above it and rising to 1 half a band below,
    so the level is doubtful exactly where the figure is above the threshold (the check never moves the
    level, so only one side of it is a doubt)."""
    if thirds is None or not np.isfinite(thirds):
        return 1.0
    return float(np.clip(LEVEL_WEAK + (threshold - thirds) / LEVEL_BAND, 0.0, 1.0))


def unsure_beats(env: np.ndarray, fps: float, times: np.ndarray) -> np.ndarray:
    """(n_beats,) bool: beats in a window of :data:`UNSURE_WINDOW` beats whose onsets do not stand out
    from those between the beats (at a quarter, half and three quarters of the way to the next beat).

    Parameters
    ----------
    env : ndarray (n_frames,)
        Onset envelope (non-negative).
    fps : float
        Its frame rate.
    times : ndarray (n_beats,)
        Beat times, seconds.
    """
    from scipy.ndimage import uniform_filter1d

    from .meter import sample_at

    if times.size < 2:
        return np.zeros(times.size, bool)
    period = np.diff(times, append=times[-1] + (times[-1] - times[-2]))
    on = sample_at(env, times, fps)
    off = np.mean([sample_at(env, times + f * period, fps) for f in (0.25, 0.5, 0.75)], axis=0)
    k = min(UNSURE_WINDOW, times.size)
    ratio = uniform_filter1d(on, size=k, mode="nearest") / np.maximum(
        uniform_filter1d(off, size=k, mode="nearest"), 1e-9)
    return ratio < UNSURE_RATIO


@dataclass(frozen=True)
class GridConfidence:
    """How sure the tracker is of a grid.

    Attributes
    ----------
    tempo, meter, phase : float
        Confidence in [0, 1] of the tempo, the meter and the bar phase (1 where the user fixed it).
    unsure : ndarray of bool, shape (n_beats,)
        Beats where the music does not show the beat (aligned with the grid's beats).
    level : float
        Confidence in [0, 1] that the beat is at the right metrical level (not at half or double the
        tempo a dancer would count); 1 where no other level was weighed. Not part of ``overall``.
    other_bpm : float or None
        The other level's tempo (BPM) the tracker weighed, named by the warning.
    downbeat_shifts : tuple of int
        The ``--downbeat-shift`` values that put the bar lines on the other beats of the bar, best-scored
        first (each in ``-meter/2 .. meter/2``), named by the warning; empty when unknown.
    """

    tempo: float
    meter: float
    phase: float
    unsure: np.ndarray
    level: float = 1.0
    other_bpm: float | None = None
    downbeat_shifts: tuple = ()

    @property
    def overall(self) -> float:
        """Geometric mean of the three parts, in [0, 1]."""
        return float(np.cbrt(max(self.tempo, 0.0) * max(self.meter, 0.0) * max(self.phase, 0.0)))

    @property
    def doubtful(self) -> bool:
        """True when a dancer should check the grid (overall low, the tempo or meter weak, the bar phase
        below even odds, :data:`PHASE_WEAK`, or the tempo level near a toss-up, :data:`LEVEL_WEAK`)."""
        return (self.overall < DOUBTFUL_BELOW or min(self.tempo, self.meter) < WEAK_PART
                or self.phase < PHASE_WEAK or self.level < LEVEL_WEAK)

    def weakest(self) -> str:
        """Name of the least sure part: 'tempo', 'meter', 'bar phase' or 'tempo level'. The level counts
        only below ``LEVEL_WEAK`` (above it the other parts say more about what to fix)."""
        parts = {"tempo": self.tempo, "meter": self.meter, "bar phase": self.phase}
        if self.level < LEVEL_WEAK:
            parts["tempo level"] = self.level
        return min(parts, key=parts.get)

    def describe(self) -> str:
        """One line, e.g. ``confidence 0.82 (tempo 0.95, meter 0.90, bar phase 0.64)``, with the tempo
        level after the bar phase where it is below 1 (``..., tempo level 0.40``)."""
        level = f", tempo level {self.level:.2f}" if self.level < 1.0 else ""
        return (f"confidence {self.overall:.2f} (tempo {self.tempo:.2f}, meter {self.meter:.2f}, "
                f"bar phase {self.phase:.2f}{level})")


def unsure_spans(times: np.ndarray, unsure: np.ndarray) -> list[tuple[float, float]]:
    """Merge runs of unsure beats into (start, end) time spans, seconds (for a plot)."""
    spans = []
    i = 0
    n = times.size
    while i < n:
        if not unsure[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and unsure[j + 1]:
            j += 1
        half = 0.5 * (times[min(j + 1, n - 1)] - times[j]) if j + 1 < n else 0.0
        spans.append((float(times[i]), float(times[j] + half)))
        i = j + 1
    return spans


def _shift_fix(shifts: tuple) -> str:
    """``--downbeat-shift -1 (the runner-up bar line; else 2 or 1)`` for ``shifts`` best first (a
    placeholder K when none are known)."""
    if not shifts:
        return "--downbeat-shift K (bar lines K beats later)"
    rest = [str(k) for k in shifts[1:]]
    if len(rest) > 1:
        rest = [", ".join(rest[:-1]) + " or " + rest[-1]]
    return f"--downbeat-shift {shifts[0]} (the runner-up bar line" + (f"; else {rest[0]})" if rest else ")")


#: Longest line the doubt warning writes, counting the ``gpchoreo: warning: `` prefix (a terminal's width
#: and what a user reads of a line).
WARNING_WIDTH = LINE_WIDTH
_PREFIX = len(WARN_PREFIX)
#: Characters of the song's name the warning keeps before it shortens the fix.
_NAME_MIN = 24


def doubt_fixes(conf: "GridConfidence") -> tuple[str, str, list[str]]:
    """The least sure part of a grid, the option that fixes it (with its numbers where the tracker has them)
    and the other fixes, in the order a user should try them.

    Returns
    -------
    weakest : str
        ``'tempo'``, ``'meter'``, ``'bar phase'`` or ``'tempo level'`` (:meth:`GridConfidence.weakest`).
    best : str
        E.g. ``--downbeat-shift -1 (the runner-up bar line; else 2 or 1)`` or ``--bpm-hint 176 (the other
        level it weighed)``.
    others : list of str
        The other fixes, each with what it does.
    """
    fixes = {"bar phase": _shift_fix(conf.downbeat_shifts),
             "meter": "--meter 3|4",
             "tempo level": "--bpm-hint BPM (the tempo you count)",
             "tempo": "--bpm BPM --offset SECONDS"}
    weakest = conf.weakest()
    if weakest == "tempo level" and conf.other_bpm:
        fixes[weakest] = f"--bpm-hint {conf.other_bpm:.0f} (the other level it weighed)"
    # the lane is no part of the confidence (no cue tells it on every song, docs/beats.md), so --offbeat is
    # only ever one of the others
    others = [v for k, v in fixes.items() if k != weakest] + ["--offbeat (beats between the song's beats)",
                                                               "--beats FILE (every beat)"]
    return weakest, fixes[weakest], others


def _part_value(conf: "GridConfidence", part: str) -> float:
    return {"tempo": conf.tempo, "meter": conf.meter, "bar phase": conf.phase, "tempo level": conf.level}[part]


def doubt_warning(conf: "GridConfidence | None", song: str) -> str | None:
    """The warning for a doubtful grid, two lines of at most :data:`WARNING_WIDTH` characters (with the
    ``gpchoreo: warning:`` prefix); None when the grid is not doubtful (or has no tracker confidence).

    The first line names what is doubtful and the one fix to try first, with its numbers; the second the other
    fixes (without their explanations) and ``gpchoreo beats SONG --explain``, which says it all
    (:func:`doubt_explanation`).
    """
    if conf is None or not conf.doubtful:
        return None
    weakest, best, others = doubt_fixes(conf)
    name = os.path.basename(str(song)) or str(song)
    # the fix with its whole explanation where it fits beside a readable name, else shorter, numbers always kept
    for fix in (best, re.sub(r"\(the [^;)]*; ", "(", best), best.split(" (")[0]):
        tail = f": doubtful beat grid ({weakest} {_part_value(conf, weakest):.2f}); try {fix}"
        if _PREFIX + len(tail) + min(len(name), _NAME_MIN) <= WARNING_WIDTH:
            break
    name = shorten(name, WARNING_WIDTH - _PREFIX - len(tail))
    options = [o.split(" (")[0] for o in others]
    more = "; all: `gpchoreo beats SONG --explain`"
    while options and len(second := "  else " + ", ".join(options) + more) > WARNING_WIDTH:
        options.pop()   # the least likely fixes go first; --explain lists them all
    if not options:
        second = "  other fixes" + more[1:]
    return f"{name}{tail}\n{second}"


def doubt_explanation(conf: "GridConfidence | None", song: str) -> list[str]:
    """What ``gpchoreo beats SONG --explain`` prints: the confidence of every part, and every fix with what it
    does, the one to try first marked; lines of at most :data:`WARNING_WIDTH` characters but for the song's name.

    Returns
    -------
    list of str
        One line each; ``["SONG: the beat grid comes from the user ..."]`` when there is no tracker confidence.
    """
    name = os.path.basename(str(song)) or str(song)
    if conf is None:
        return [f"{name}: the grid is the one given (--bpm or --beats); the tracker was not asked"]
    lines = [f"{name}: {conf.describe()}",
             "  doubtful: " + ("yes" if conf.doubtful else "no") + f" (a part below {WEAK_PART:.2f}, the bar phase "
             f"below {PHASE_WEAK:.2f}, the tempo level below {LEVEL_WEAK:.2f} or overall below {DOUBTFUL_BELOW:.2f})"]
    weakest, best, others = doubt_fixes(conf)
    lines.append(f"  the least sure part: {weakest} ({_part_value(conf, weakest):.2f})")
    lines.append(f"  try first: {best}")
    lines.extend(f"  else:      {o}" for o in others)
    lines.append(f"  look:      gpchoreo beats {name} --plot grid.png (the grid over the onsets, unsure beats "
                 "shaded)")
    return lines
