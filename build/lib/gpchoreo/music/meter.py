"""Meter and bar phase from beat-synchronous accent and harmony cues.

Given the beats of a song, every beat gets a few *cues*: the onset below ``LOW_HZ`` (kick, bass), the
onset above it (snare, claps, hi-hat, chords), the full-band onset, the harmonic (chroma) change and the
bass-note change from the previous beat, and the loudness. The meter ``M`` (3 or 4) is the grouping under
which the cues differ most between the positions in the bar, measured per cue by the one-way ANOVA F
statistic of the cue grouped by ``beat index mod M`` (an F statistic, unlike a max-minus-median contrast,
has the same null distribution whatever ``M`` is, so 3 and 4 compete fairly). The bar phase is the
position whose beats carry the largest weighted mean cue (:data:`PHASE_WEIGHTS`: the kick, the bass and
the harmony move on beat 1, the sounds above the bass fall off it; a harmony change pushed up to half a beat
early counts for the beat it anticipates, :func:`pushed_change`; and, over whole bars, the chord and the
bass note hold through the bar that starts on beat 1, :func:`bar_unity`).

The bar phase is one for the song unless a change mid-song pays (:func:`bar_positions`, a Viterbi path over
the beats' places in the bar, :data:`PHASE_CHANGE` per change): a beat lost in a break or gained at a
bridge, or a real 2/4 bar, would otherwise move every later bar line by a beat (issue 21, round 3; the price
chosen on the TUNE songs, ``benchmarks/studies/slips.py --sweep``).

The two-bar harmony change (:func:`bar_novelty`) used to overrule these cues between beat 1 and beat 3 in
4/4. On excerpts of the TUNE songs (``benchmarks/beats.py --excerpts``) it was no better than a coin there
and caused every bar line half a bar off, while the weighted cues alone picked beat 1 against beat 3 on all
of them; it is kept for the benchmarks only.

Both were chosen on the TUNE part of ``benchmarks/beats.py`` (all 14 meters right, all 14 bar phases as
madmom's or the annotation's, and beat 1 as madmom's on all 41 of its excerpts where the beats and the meter
match); no constant was set on the REPORT part, but the pushed reading's idea came partly from a diagnosis
of a REPORT song (see that script's docstring).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Weights of the per-beat cues (z-scored over the song) in the meter choice. The F statistic does not
#: care which way a cue leans, only how much it differs between the positions in the bar.
WEIGHTS = {"low": 1.0, "onset": 0.5, "change": 1.0, "bass_change": 1.0, "loud": 0.25}
#: Weights of the cues in the bar phase: how much each says "this beat is beat 1". The bass note changes
#: mostly on beat 1 (the chord root moves with the bar); it is what tells the bar line in songs whose kick
#: is the same on every beat (four-on-the-floor). The kick and the bass land on beat 1, while what sounds
#: above the bass - the backbeat snare or clap on 2 and 4, the waltz's "pah-pah" chords on 2 and 3 - falls
#: off it: onsets above ``LOW_HZ`` count *against* a beat as beat 1, as much as the low band counts for it.
#: (The full-band onset, which is mostly those upper bands, used to count for beat 1 and put a jazz
#: combo's bar lines on its backbeat; chosen on the TUNE part of ``benchmarks/beats.py``, leave-one-out.)
#: The chord and bass-note changes are read two ways, ``PUSHED`` of their weight each way: as they fall
#: on the beat (``change``, ``bass_change``) and as *pushed* (``*_pushed``, :func:`pushed_change`), where
#: a change up to half a beat before a beat belongs to that beat.
PUSHED = 0.5
#: Weight of each of the two bar-level cues (:func:`bar_unity` of the chroma and of the bass chroma): the
#: chord and the bass note hold through the bar that starts on beat 1 and change across its bar line, so
#: a bar drawn from the wrong beat mixes two of them. Chosen on the TUNE part, whole songs and excerpts,
#: leave one song out (``benchmarks/studies/bar_phase.py --table``).
BAR_WEIGHT = 0.1
PHASE_WEIGHTS = {"low": 1.0, "high": -1.0, "change": 1.0 - PUSHED, "change_pushed": PUSHED,
                 "bass_change": 1.0 - PUSHED, "bass_change_pushed": PUSHED, "loud": 0.25,
                 "bar_unity": BAR_WEIGHT, "bass_bar_unity": BAR_WEIGHT}
#: the cues of PHASE_WEIGHTS that depend on the meter (computed in :func:`phase_scores`, not in beat_sync)
BAR_CUES = ("bar_unity", "bass_bar_unity")
METERS = (3, 4)


def sample_at(x: np.ndarray, times: np.ndarray, fps: float, width: int = 2) -> np.ndarray:
    """(n,) max of frame signal ``x`` within ±``width`` frames of each of ``times`` (seconds)."""
    idx = np.round(times * fps).astype(np.int64)
    out = np.zeros(times.size)
    for d in range(-width, width + 1):
        j = np.clip(idx + d, 0, x.size - 1)
        out = np.maximum(out, x[j])
    return out


def _per_beat_chroma(chroma: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """(n_beats, 12) unit-length mean chroma from each beat to the next (frame ``bounds`` (n_beats + 1,))."""
    c = np.stack([chroma[:, a:max(a + 1, b)].mean(axis=1) for a, b in zip(bounds[:-1], bounds[1:])])
    return c / np.maximum(np.linalg.norm(c, axis=1, keepdims=True), 1e-9)


def _change(cn: np.ndarray) -> np.ndarray:
    """(n_beats,) cosine distance of each beat's chroma from the previous beat's (0 for the first)."""
    out = np.zeros(cn.shape[0])
    out[1:] = 1.0 - np.sum(cn[1:] * cn[:-1], axis=1)
    return out


def pushed_change(chroma: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """(n_beats,) harmony change at each beat, read so that a change pushed up to half a beat early counts.

    Players anticipate the bar line: the chord or the bass note that belongs to beat 1 often arrives on
    the "and" of the beat before (a push), and it is the same harmonic event. The beat-to-beat change
    (:func:`_change` of whole-beat windows) splits such a change between the beat before and the beat;
    here the half beat just before each beat is left out of the comparison: the chroma of the half beat
    from the beat, ``[t_i, t_i + P/2)``, against that of the half beat before the preceding off-beat,
    ``[t_i - P, t_i - P/2)``. A change anywhere in ``(t_i - P/2, t_i]`` (pushed, or on the beat) shows
    in full at beat ``i`` and not at all at the beats around it.

    Parameters
    ----------
    chroma : ndarray (12, n_frames)
        Frame chroma (harmony or bass).
    idx : ndarray of int (n_beats,)
        Beat frames, increasing.

    Returns
    -------
    ndarray (n_beats,)
        Cosine distance, 0 at the first beat.
    """
    n, nfr = idx.size, chroma.shape[1]
    out = np.zeros(n)
    if n < 2:
        return out
    nxt = np.concatenate([idx[1:], [min(nfr, 2 * idx[-1] - idx[-2])]])
    mid = (idx + nxt) // 2  # the off-beat after each beat (frame)
    cum = np.concatenate([np.zeros((chroma.shape[0], 1)), np.cumsum(chroma, axis=1, dtype=np.float64)], axis=1)
    first_half = (cum[:, np.maximum(mid, idx + 1).clip(max=nfr)] - cum[:, idx]).T  # (n, 12): [t_i, t_i + P/2)
    a, b = first_half[:-1], first_half[1:]
    cos = np.sum(a * b, axis=1) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-12)
    out[1:] = 1.0 - cos
    return out


def beat_sync(feat, t: np.ndarray) -> dict:
    """Per-beat cues of a song.

    Parameters
    ----------
    feat : features.Features
        Frame features.
    t : ndarray (n_beats,)
        Beat times, seconds.

    Returns
    -------
    dict of ndarray (n_beats,)
        ``low``, ``onset``, ``high`` (onset at the beat: below ``LOW_HZ``, all bands, above), ``change``,
        ``bass_change`` (chroma / bass chroma change from the previous beat), ``change_pushed``,
        ``bass_change_pushed`` (the same read with pushes, :func:`pushed_change`), ``loud`` (mean level
        until the next beat, dB), ``chroma`` and ``bass_chroma`` (n_beats, 12: unit-length mean chroma of
        each beat).
    """
    fps = feat.fps
    idx = np.clip(np.round(t * fps).astype(np.int64), 0, feat.onset.size - 1)
    bounds = np.concatenate([idx, [feat.onset.size]])
    cn = _per_beat_chroma(feat.chroma, bounds)
    cb = _per_beat_chroma(feat.bass, bounds)
    loud = np.array([feat.rms[a:max(a + 1, b)].mean() for a, b in zip(bounds[:-1], bounds[1:])])
    return {
        "low": sample_at(feat.low, t, fps),
        "onset": sample_at(feat.onset, t, fps),
        "high": sample_at(feat.high, t, fps),
        "change": _change(cn),
        "bass_change": _change(cb),
        "change_pushed": pushed_change(feat.chroma, idx),
        "bass_change_pushed": pushed_change(feat.bass, idx),
        "loud": loud,
        "chroma": cn,
        "bass_chroma": cb,
    }


def _z(x: np.ndarray) -> np.ndarray:
    s = x.std()
    return (x - x.mean()) / s if s > 0 else np.zeros_like(x)


def f_statistic(x: np.ndarray, meter: int) -> float:
    """One-way ANOVA F of ``x`` (n,) grouped by ``index mod meter`` (1 on average for no structure; 1 for a
    constant ``x``, which is no evidence for either meter, not a log of 0 in the meter margin)."""
    n = x.size
    if n < 2 * meter or not np.ptp(x) > 0:
        return 1.0
    groups = [x[p::meter] for p in range(meter)]
    mu = x.mean()
    ss_between = sum(g.size * (g.mean() - mu) ** 2 for g in groups)
    ss_within = sum(((g - g.mean()) ** 2).sum() for g in groups)
    return float((ss_between / (meter - 1)) / max(ss_within / (n - meter), 1e-12))


def bar_unity(chroma: np.ndarray, meter: int) -> np.ndarray:
    """(n_beats,) how much one chord (or bass note) fills the bar that starts at each beat.

    The length of the mean of the unit beat chromas of beats ``[i, i + meter)``: 1 when they are all
    alike, lower when the window mixes harmonies. Chords and bass notes change mostly on bar lines, so
    the bar drawn from beat 1 is the most uniform and one drawn from any other beat straddles a change.
    Unlike the beat-to-beat changes, this reads the whole bar, so a change that is smeared over a beat
    or two (an arpeggio, a walking bass) still counts for the bar it belongs to. Windows that would leave
    the song get the mean of the others (neutral once z-scored).

    Parameters
    ----------
    chroma : ndarray (n_beats, 12)
        Unit-length chroma per beat (``beat_sync``'s ``chroma`` or ``bass_chroma``).
    meter : int
        Beats per bar.
    """
    n = chroma.shape[0]
    out = np.zeros(n)
    if n < meter + 1:
        return out
    cum = np.vstack([np.zeros((1, chroma.shape[1])), np.cumsum(chroma, axis=0)])
    i = np.arange(n - meter + 1)
    out[i] = np.linalg.norm(cum[i + meter] - cum[i], axis=1) / meter
    out[n - meter + 1:] = out[i].mean()
    return out


def downbeat_cue(sync: dict, meter: int, weights: dict | None = None) -> np.ndarray:
    """(n_beats,) how much each beat looks like a downbeat: the weighted sum of the z-scored cues
    (``weights`` default :data:`PHASE_WEIGHTS`; the :data:`BAR_CUES` are computed here, for this meter)."""
    n = sync["low"].size
    total = np.zeros(n)
    for k, w in (PHASE_WEIGHTS if weights is None else weights).items():
        if w == 0:
            continue
        if k in BAR_CUES:
            x = bar_unity(sync["bass_chroma" if k.startswith("bass") else "chroma"], meter)
        else:
            x = sync[k]
        total += w * _z(x)
    return total


def phase_scores(sync: dict, meter: int, weights: dict | None = None) -> np.ndarray:
    """(meter,) how strongly the beats at each position look like downbeats (the mean of
    :func:`downbeat_cue` over the beats at each position)."""
    return _per_phase(downbeat_cue(sync, meter, weights), meter)


def _per_phase(cue: np.ndarray, meter: int) -> np.ndarray:
    """(meter,) mean of ``cue`` (n_beats,) over the beats ``p, p + meter, ...`` of each phase ``p``."""
    return np.array([cue[p::meter].mean() if p < cue.size else 0.0 for p in range(meter)])


def signed_shift(k: int, meter: int) -> int:
    """The ``--downbeat-shift`` that puts beat 1 on place ``k`` (0 .. meter - 1) of the bar: ``k`` beats
    later, or ``meter - k`` earlier when that is the shorter way (each within ``-meter/2 .. meter/2``)."""
    return int(k - meter if k > meter / 2 else k)


def bar_novelty(chroma: np.ndarray, meter: int) -> np.ndarray:
    """(n_beats,) how much the harmony of the two bars from each beat differs from the two bars before it.

    Cosine distance between the summed beat chroma of beats ``[i, i + 2 meter)`` and ``[i - 2 meter, i)``
    (0 where a window would leave the song). Phrases and chord progressions start on a bar line, so this
    was meant to be larger on beat 1 than on beat 3. No longer used by :func:`infer_meter_phase` (see the
    module docstring); ``benchmarks/studies/bar_phase.py`` still compares against it.
    """
    n = chroma.shape[0]
    span = 2 * meter
    out = np.zeros(n)
    if n < 2 * span + 1:
        return out
    cum = np.vstack([np.zeros((1, chroma.shape[1])), np.cumsum(chroma, axis=0)])
    i = np.arange(span, n - span + 1)
    after = cum[i + span] - cum[i]
    before = cum[i] - cum[i - span]
    cos = np.sum(after * before, axis=1) / np.maximum(
        np.linalg.norm(after, axis=1) * np.linalg.norm(before, axis=1), 1e-12)
    out[i] = 1.0 - cos
    return out


@dataclass(frozen=True)
class MeterChoice:
    """The meter and bar phase a song's cues point to, and how clearly.

    Attributes
    ----------
    meter : int
        Beats per bar.
    phase : int
        Beats ``phase, phase + meter, ...`` (indices into the tracked beats) are downbeats.
    meter_margin : float
        Weighted sum over the cues of ``log F(3) - log F(4)`` (positive: 3/4); its size says how clear
        the meter is (0 when the meter was given).
    phase_margin : float
        Best whole-song phase score minus the runner-up, in z units (0: a tie). It stays the whole-song lead
        where the bar phase changes mid-song: the lead of the path over the other shifts (``shift_scores``)
        is biased upwards, as the path chose its changes to raise it, and on fresh part D
        (``benchmarks/fresh.py``, held out) it would have warned 5 of the 29 wrong songs instead of 16.
    phase_scores : ndarray (meter,)
        Mean downbeat cue of the beats ``p, p + meter, ...`` for each one phase ``p`` of the whole song.
    shift_scores : ndarray (meter,)
        Mean downbeat cue of the beats that would be beat 1 with every bar line moved by
        :func:`signed_shift` ``(k, meter)`` beats (the ``--downbeat-shift`` the warning would name,
        :meth:`BeatGrid.shift_downbeat`), ``k = 0 .. meter - 1``; ``k = 0`` is the grid as tracked. Where
        the bar phase changes mid-song these follow its stretches, as the shift does: the hints the
        warning names are ranked by them.
    positions : ndarray of int (n_beats,), optional
        Each beat's place in its bar (0 = beat 1), where the bar phase changes mid-song
        (:func:`bar_positions`); None when one phase holds for the whole song (``phase``).
    """

    meter: int
    phase: int
    meter_margin: float
    phase_margin: float
    phase_scores: np.ndarray
    shift_scores: np.ndarray
    positions: np.ndarray | None = None

    def numbers(self, n_beats: int, offset: int = 0) -> np.ndarray:
        """(n_beats,) beat numbers (1 = beat 1) of a grid whose beats ``offset .. offset + n`` are the
        tracked beats these cues were read on; beats before and after them continue the first and last
        bar phase."""
        k = np.arange(n_beats) - offset
        if self.positions is None or self.positions.size == 0:
            return (k - self.phase) % self.meter + 1
        pos = self.positions
        inner = np.clip(k, 0, pos.size - 1)
        return (pos[inner] + k - inner) % self.meter + 1


def infer_meter_phase(sync: dict, meter: int | None = None, extra_cue: np.ndarray | None = None) -> MeterChoice:
    """Meter (3 or 4, unless given) and bar phase from the per-beat cues of :func:`beat_sync`.

    ``extra_cue`` (n_beats,), in the z units of :func:`downbeat_cue`, is added to the downbeat cue of
    every beat before the bar phase is chosen (the beat network's downbeat evidence,
    :func:`gpchoreo.music.net_cues.downbeat_evidence`); it does not take part in the meter's choice.
    """
    margin = 0.0
    if meter is None:
        for k, w in WEIGHTS.items():
            x = _z(sync[k])
            margin += w * (np.log(f_statistic(x, 3)) - np.log(f_statistic(x, 4)))
        meter = 3 if margin > 0 else 4
    meter = int(meter)
    cue = downbeat_cue(sync, meter)
    if extra_cue is not None:
        cue = cue + np.asarray(extra_cue, dtype=np.float64)
    n = cue.size
    sc = _per_phase(cue, meter)
    phase = int(np.argmax(sc))
    pos = bar_positions(cue, meter, phase)
    if pos is None:
        shift = sc[(phase + np.arange(meter)) % meter]
    else:   # every bar line moved, as BeatGrid.shift_downbeat moves them for the hint that names k
        lines = np.flatnonzero(pos == 0)
        shift = np.zeros(meter)
        for k in range(meter):
            moved = lines + signed_shift(k, meter)
            moved = moved[(moved >= 0) & (moved < n)]
            shift[k] = cue[moved].mean() if moved.size else 0.0
    lead = float(sc[phase] - np.max(np.delete(sc, phase))) if meter > 1 else 0.0
    return MeterChoice(meter=meter, phase=phase, meter_margin=float(margin), phase_margin=lead,
                       phase_scores=sc, shift_scores=shift, positions=pos)


#: The price of a change of bar phase mid-song, in standard deviations of the per-beat downbeat cue
#: (:func:`bar_positions`): the beats after a change must look that much more like beat 1 on the new
#: phase than on the old one, summed over the stretch (about ``PHASE_CHANGE`` bars of clear evidence).
#: On the TUNE songs (``benchmarks/studies/slips.py --part tune --sweep inf,2,3,4,6,7,...,16,24``) 8 to 14
#: were best and alike (the cha-cha C_2 mended, downbeat F 0.81 -> 0.89; no song worse), below 8 songs
#: lost bar lines to false changes, from 16 C_2 kept its slip; 12 leans to the safe side of that range.
PHASE_CHANGE = 12.0


def bar_positions(cue: np.ndarray, meter: int, phase: int, change: float | None = None) -> np.ndarray | None:
    """Each beat's place in its bar when the bar phase changes mid-song, or None when it does not.

    One bar phase for a whole song fails when the beat count slips: a beat lost in a quiet break or one
    too many at a bridge (or a real 2/4 or 5/4 bar) moves every later bar line by a beat. Here the bar
    phase is decided per stretch by a Viterbi path over the beats, whose state is the beat's place in the
    bar: it moves on by one each beat, and may instead stay (a bar one beat longer) or skip one (a bar one
    beat shorter) at the price ``change``; each beat at place 0 earns its downbeat cue. So a change of
    phase is made only where the cue, over the stretch after it, pays for it; a half-bar move costs two.

    Parameters
    ----------
    cue : ndarray (n_beats,)
        :func:`downbeat_cue` of each beat.
    meter : int
        Beats per bar (>= 2).
    phase : int
        The song's one bar phase (beats ``phase, phase + meter, ...`` are beat 1), kept where no change
        pays.
    change : float, optional
        The price of a change in standard deviations of ``cue``; default :data:`PHASE_CHANGE`.

    Returns
    -------
    ndarray of int (n_beats,) or None
        Place in the bar (0 = beat 1) per beat; None when the best path makes no change.
    """
    change = PHASE_CHANGE if change is None else float(change)
    n = cue.size
    if meter < 2 or n < 2 * meter:
        return None
    c = cue / max(float(cue.std()), 1e-12)
    gain = np.zeros((n, meter))
    gain[:, 0] = c
    score = gain[0].copy()
    back = np.zeros((n, meter), dtype=np.int8)  # 0: moved on, 1: stayed, 2: skipped one
    s = np.arange(meter)
    for i in range(1, n):
        on = score[(s - 1) % meter]
        stay = score - change
        skip = score[(s - 2) % meter] - change
        best = np.argmax(np.stack([on, stay, skip]), axis=0)
        score = np.choose(best, [on, stay, skip]) + gain[i]
        back[i] = best
    pos = np.empty(n, dtype=np.int64)
    pos[-1] = int(np.argmax(score))
    for i in range(n - 1, 0, -1):
        pos[i - 1] = (pos[i] - (1, 0, 2)[back[i, pos[i]]]) % meter
    if np.all(np.diff(pos) % meter == 1):
        return None
    return pos
