"""MIDI for the beat network's training set: the grid of a MIDI file, and procedurally composed songs.

Used by ``scripts/make_beat_data.py`` (issue 21). Needs ``mido`` (the ``train`` extra).

The labels of every training piece come from one function, :func:`midi_grid`: the beats and bar lines that a
MIDI file's tempo map and time signatures define. For the Groove files that is the metronome the drummers
played to; for freedoom's songs the grid their composers wrote in; for :func:`compose` the grid it writes
itself (intros without drums, breaks, half-time bridges, inserted 2/4 bars, fills, ritardandi, swing, 3/4
and 6/8), so every rendered second has an exact label.
"""

from __future__ import annotations

from dataclasses import dataclass

import mido
import numpy as np

TPB = 960  # ticks per quarter note of the files compose() writes


def _absolute(mid: mido.MidiFile):
    """(tick, message) of every message of every track, in time order (ties keep track order)."""
    out = []
    for ti, track in enumerate(mid.tracks):
        t = 0
        for k, msg in enumerate(track):
            t += msg.time
            out.append((t, ti, k, msg))
    out.sort(key=lambda r: (r[0], r[1], r[2]))
    return [(t, m) for t, _, _, m in out]


def midi_grid(mid: mido.MidiFile, end_seconds: float | None = None):
    """Beats and downbeats that a MIDI file's tempo map and time signatures define.

    A simple meter n/d has n beats of a 1/d note per bar; a compound one (6/8, 9/8, 12/8, 6/16: n a multiple
    of 3 above 3, d >= 8) has n/3 beats of three 1/d notes. Bars start at tick 0 and at every
    time-signature change (a file with none is in 4/4). Beats run up to the last note-on (plus one beat) or
    ``end_seconds``, whichever is earlier.

    Returns
    -------
    times : ndarray of float64, shape (n,)
        Beat times, seconds from the file's start.
    numbers : ndarray of int64, shape (n,)
        Position in the bar, 1 = downbeat.
    """
    tpb = mid.ticks_per_beat
    events = _absolute(mid)
    tempos = [(0, 500000)]
    sigs = [(0, 4, 4)]
    last_note = 0
    for t, m in events:
        if m.type == "set_tempo":
            if tempos[-1][0] == t:
                tempos[-1] = (t, m.tempo)
            else:
                tempos.append((t, m.tempo))
        elif m.type == "time_signature":
            if sigs[-1][0] == t:
                sigs[-1] = (t, m.numerator, m.denominator)
            else:
                sigs.append((t, m.numerator, m.denominator))
        elif m.type == "note_on" and m.velocity > 0:
            last_note = t
    tt = np.array([t for t, _ in tempos], dtype=np.float64)
    us = np.array([u for _, u in tempos], dtype=np.float64)
    # seconds at each tempo change
    sec_at = np.concatenate([[0.0], np.cumsum(np.diff(tt) * us[:-1] / 1e6 / tpb)])

    def seconds(ticks):
        ticks = np.asarray(ticks, dtype=np.float64)
        i = np.searchsorted(tt, ticks, side="right") - 1
        return sec_at[i] + (ticks - tt[i]) * us[i] / 1e6 / tpb

    times, numbers = [], []
    for j, (t0, num, den) in enumerate(sigs):
        compound = den >= 8 and num % 3 == 0 and num > 3
        beat = tpb * 4.0 / den * (3 if compound else 1)
        per_bar = num // 3 if compound else num
        t1 = sigs[j + 1][0] if j + 1 < len(sigs) else last_note + beat
        k = 0
        while t0 + k * beat < t1 - 1e-6:
            times.append(t0 + k * beat)
            numbers.append(k % per_bar + 1)
            k += 1
    sec = seconds(times)
    keep = np.ones(sec.size, dtype=bool) if end_seconds is None else sec <= end_seconds
    return sec[keep], np.asarray(numbers, dtype=np.int64)[keep]


# ---------------------------------------------------------------------------------------------- compose
MAJOR = [0, 2, 4, 5, 7, 9, 11]
MINOR = [0, 2, 3, 5, 7, 8, 10]
PROGRESSIONS = [[0, 4, 5, 3], [0, 5, 3, 4], [0, 3, 4, 4], [5, 3, 0, 4], [0, 3, 0, 4], [1, 4, 0, 0],
                [0, 0, 3, 4], [0, 6, 5, 4], [0, 3, 1, 4], [3, 4, 0, 5]]
BASS = [32, 33, 34, 35, 36, 37, 38, 39, 0, 43]
CHORDS = [0, 1, 2, 4, 5, 16, 17, 19, 24, 25, 26, 27, 48, 49, 50, 52, 61, 88, 89, 90, 91, 11, 12]
LEADS = [73, 65, 66, 56, 40, 41, 80, 81, 11, 71, 68, 22, 0, 26, 8, 13]
KITS = [0, 8, 16, 24, 25, 32, 40]  # GM percussion kits (bank 128)
KICK, SNARE, HAT, OPEN_HAT, RIDE, CRASH, TOM_HI, TOM_MID, TOM_LO, SIDE = 36, 38, 42, 46, 51, 49, 50, 47, 43, 37


class Grooves:
    """Drum performances from the Groove MIDI Dataset as bars of (position in beats, pitch, velocity).

    Positions keep the drummer's timing against the metronome (beats from the bar start, not quantised).
    """

    def __init__(self, files):
        self.files = list(files)
        self._cache = {}

    def bars(self, i: int, per_bar: int = 4):
        if i not in self._cache:
            mid = mido.MidiFile(self.files[i])
            tpb = mid.ticks_per_beat
            notes = [(t / tpb, m.note, m.velocity) for t, m in _absolute(mid)
                     if m.type == "note_on" and m.velocity > 0]
            n_bars = int(notes[-1][0] // per_bar) + 1 if notes else 0
            bars = [[] for _ in range(n_bars)]
            for pos, p, v in notes:
                b = int(pos // per_bar)
                bars[b].append((pos - b * per_bar, p, v))
            self._cache[i] = [b for b in bars if len(b) >= 3]
        return self._cache[i]


def _pattern_drums(rng, n_beats, sub, fill=False):
    """A procedural drum bar: (pos in beats, pitch, velocity). Used for 6/8 and some 3/4 bars."""
    out = []
    if fill:
        step = 1.0 / (sub * (2 if sub == 2 else 1))
        toms = [TOM_HI, TOM_MID, TOM_LO, SNARE]
        for k in range(int(round(n_beats / step))):
            out.append((k * step, toms[min(3, int(4 * k * step / n_beats))], int(rng.integers(70, 110))))
        return out
    hat = RIDE if rng.random() < 0.3 else HAT
    for b in range(n_beats):
        for s in range(sub):
            out.append((b + s / sub, hat, int(rng.integers(50, 90 if s == 0 else 70))))
        if b == 0:
            out.append((0.0, KICK, int(rng.integers(90, 120))))
        elif n_beats == 2 or (n_beats == 3 and b >= 1) or b % 2 == 1:
            out.append((float(b), SNARE if n_beats != 3 else SIDE, int(rng.integers(70, 105))))
        elif rng.random() < 0.6:
            out.append((float(b), KICK, int(rng.integers(80, 110))))
    return out


def _plan_sections(rng, meter):
    """[(kind, n_bars)] for one song: intro, verses, choruses, a break or bridge, an outro."""
    sections = [("intro", int(rng.choice([2, 4, 4, 8])))]
    for _ in range(int(rng.integers(2, 4))):
        sections += [("verse", int(rng.choice([4, 8, 8]))), ("chorus", int(rng.choice([4, 8])))]
        r = rng.random()
        if r < 0.35:
            sections.append(("break", int(rng.choice([1, 2, 4]))))
        elif r < 0.6 and meter == 4:
            sections.append(("halftime", int(rng.choice([4, 8]))))
    sections.append(("outro", int(rng.choice([2, 4]))))
    return sections


@dataclass(frozen=True)
class TempoFeel:
    """How a composed song's bars and tempo go (:func:`bars_and_tempo`, :func:`ritardando`).

    Attributes
    ----------
    short_bar : float
        Chance of a 2-beat bar inserted after each verse or chorus bar group in 3 or more beats (0: never).
    drift : float
        The tempo drifts linearly to ``1 + d`` times itself by the end, ``d`` uniform in [-drift, drift].
    jump, jump_range, jump_limits : float, (float, float), (float, float)
        Chance of a tempo jump at a change of section, its factor's range, and the bounds the new tempo is
        kept in, as factors of the style's lowest and highest BPM.
    rit, rit_beats : float, (int, int)
        Chance of a ritardando at the end, and its length in beats, [low, high).
    """

    short_bar: float
    drift: float
    jump: float
    jump_range: tuple
    jump_limits: tuple
    rit: float
    rit_beats: tuple


#: The first set's songs (:func:`compose`).
FEEL_V1 = TempoFeel(short_bar=0.15, drift=0.04, jump=0.08, jump_range=(0.85, 1.18), jump_limits=(0.9, 1.1),
                    rit=0.5, rit_beats=(4, 12))


def bars_and_tempo(rng, sections, meter: int, bpm: float, bpm_range, feel: TempoFeel):
    """The bars of a song's sections and the tempo of every beat.

    Returns
    -------
    bars : list of [beats in bar, section kind, last bar of its section?]
        ``meter`` beats each, and the short bars ``feel`` inserts.
    beat_bpm : ndarray of float, shape (n_beats,)
        ``bpm``, jumping at some changes of section, with a linear drift.
    """
    bars = []
    for kind, n in sections:
        for b in range(n):
            bars.append([meter, kind, b == n - 1])
        if feel.short_bar and meter >= 3 and kind in ("verse", "chorus") and rng.random() < feel.short_bar:
            bars.append([2, kind, True])  # an inserted 2/4 bar
    lo, hi = bpm_range
    cur, drift, prev = bpm, rng.uniform(-feel.drift, feel.drift), None
    beat_bpm = []
    for bar in bars:
        if prev is not None and bar[1] != prev and rng.random() < feel.jump:
            low, high = lo * feel.jump_limits[0], hi * feel.jump_limits[1]
            cur = float(np.clip(cur * rng.uniform(*feel.jump_range), low, high))
        prev = bar[1]
        beat_bpm += [cur] * bar[0]
    return bars, np.array(beat_bpm) * (1 + drift * np.linspace(0, 1, len(beat_bpm)))


def ritardando(rng, beat_bpm: np.ndarray, feel: TempoFeel) -> int:
    """Slow the song's last beats to 0.55-0.85 of their tempo (sometimes, as ``feel`` says), in place.

    Returns the number of beats slowed (0: none).
    """
    n_rit = int(rng.integers(*feel.rit_beats)) if rng.random() < feel.rit else 0
    if n_rit:
        beat_bpm[-n_rit:] *= np.linspace(1.0, rng.uniform(0.55, 0.85), n_rit)
    return n_rit


def fit_bars(bars, beat_bpm, max_seconds: float):
    """The whole bars of a song (and their beats' tempi) that start before ``max_seconds``, plus one beat."""
    sec = np.cumsum(60.0 / beat_bpm)
    n_beats = int(np.searchsorted(sec, max_seconds)) + 1
    keep, total = [], 0
    for bar in bars:
        if total + bar[0] > n_beats:
            break
        keep.append(bar)
        total += bar[0]
    return keep, beat_bpm[:total]


def compose(rng: np.random.Generator, grooves: Grooves, groove_beats: list[int], groove_fills: list[int],
            max_seconds: float = 150.0) -> tuple[mido.MidiFile, dict]:
    """A song in MIDI with drums from a Groove performance, bass, chords and a melody, and its own grid.

    Returns the file and a description of what was drawn (meter, tempo, sections, instruments), for the
    data set's manifest.
    """
    meter_kind = rng.choice(["4/4", "3/4", "6/8"], p=[0.7, 0.18, 0.12])
    compound = meter_kind == "6/8"
    meter = 2 if compound else int(meter_kind[0])
    sub = 3 if compound else 2
    quarters_per_beat = 1.5 if compound else 1.0
    lo, hi = (45.0, 110.0) if compound else (60.0, 200.0)
    bpm = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
    swing = float(rng.uniform(0.56, 0.67)) if (not compound and rng.random() < 0.25) else 0.5
    sections = _plan_sections(rng, meter)
    # the tempo of every beat: a slow drift, sometimes a jump between sections, a ritardando at the end
    bars, beat_bpm = bars_and_tempo(rng, sections, meter, bpm, (lo, hi), FEEL_V1)
    n_rit = ritardando(rng, beat_bpm, FEEL_V1)
    if rng.random() < 0.1:  # an accelerando into a chorus
        j = int(rng.integers(0, max(1, len(beat_bpm) - 16)))
        beat_bpm[j:j + 16] *= np.linspace(0.85, 1.0, 16)
    bars, beat_bpm = fit_bars(bars, beat_bpm, max_seconds)
    sec, total = np.cumsum(60.0 / beat_bpm), beat_bpm.size

    # instruments
    key = int(rng.integers(0, 12))
    scale = MAJOR if rng.random() < 0.6 else MINOR
    prog = PROGRESSIONS[int(rng.integers(len(PROGRESSIONS)))]
    inst = {"bass": int(rng.choice(BASS)), "chords": int(rng.choice(CHORDS)), "lead": int(rng.choice(LEADS)),
            "kit": int(rng.choice(KITS))}
    chord_style = rng.choice(["hold", "comp", "arp", "offbeat"] if meter != 3 else ["hold", "oompah", "arp"])
    bass_style = rng.choice(["root", "roots", "walk", "push"])
    groove = int(rng.choice(groove_beats))
    gbars = grooves.bars(groove)
    gfill = grooves.bars(int(rng.choice(groove_fills))) if groove_fills else []
    drumless_intro = rng.random() < 0.7
    use_pattern = compound or (meter == 3 and rng.random() < 0.5) or not gbars
    jitter = rng.uniform(0.0, 0.012)  # seconds of timing noise of the composed parts

    notes = []  # (start in beats, length in beats, channel, pitch, velocity)

    start = 0
    gi = int(rng.integers(0, max(1, len(gbars))))
    for bi, (nb, kind, last) in enumerate(bars):
        deg = prog[bi % len(prog)]
        root = 36 + key + scale[deg % 7]
        triad = [scale[(deg + k) % 7] + 12 * ((deg + k) // 7) for k in (0, 2, 4)]
        chord = [48 + key + s for s in triad]
        vel = int(rng.integers(60, 100))
        drums = kind not in ("break",) and not (kind == "intro" and drumless_intro)
        harmony = not (kind == "break" and rng.random() < 0.5)
        # drums
        if drums:
            if last and rng.random() < 0.5:
                pat = [(p, n, v) for p, n, v in (gfill[int(rng.integers(len(gfill)))] if gfill and not use_pattern
                       else _pattern_drums(rng, nb, sub, fill=True)) if p < nb]
            elif use_pattern:
                pat = _pattern_drums(rng, nb, sub)
            elif kind == "halftime":
                g = gbars[gi % len(gbars)]
                pat = [(2 * p - (nb if bi % 2 else 0), n, v) for p, n, v in g]
                pat = [(p, n, v) for p, n, v in pat if 0 <= p < nb]
                gi += bi % 2
            else:
                pat = [(p, n, v) for p, n, v in gbars[gi % len(gbars)] if p < nb]
                gi += 1
            if bi > 0 and bars[bi - 1][1] != kind and rng.random() < 0.6:
                pat.append((0.0, CRASH, 100))
            notes += [(start + p, 0.25, 9, n, v) for p, n, v in pat]
        if harmony:
            # bass
            if bass_style == "root" or kind == "intro":
                notes.append((start, nb * 0.9, 0, root, vel))
            elif bass_style == "roots":
                notes += [(start + b, 0.8, 0, root + (7 if b % 2 and rng.random() < 0.4 else 0), vel)
                          for b in range(nb)]
            elif bass_style == "walk":
                walk = [root, root + scale[2], root + 7, root + scale[5] - 12 + 12]
                notes += [(start + b, 0.9, 0, walk[b % 4], vel) for b in range(nb)]
            else:  # pushed: the chord's root arrives an eighth before the bar
                notes.append((start, 0.4, 0, root, vel))
                notes += [(start + b + 0.5, 0.4, 0, root + (0 if b % 2 else 12), vel - 10) for b in range(nb)]
            # chords
            cv = vel - 15
            if chord_style == "hold":
                notes += [(start, nb * 0.95, 1, p, cv) for p in chord]
            elif chord_style == "comp":
                for b in range(nb):
                    if rng.random() < 0.7:
                        notes += [(start + b + (0.5 if rng.random() < 0.4 else 0), 0.4, 1, p, cv) for p in chord]
            elif chord_style == "offbeat":
                notes += [(start + b + 0.5, 0.3, 1, p, cv) for b in range(nb) for p in chord]
            elif chord_style == "oompah":
                notes += [(start + b, 0.5, 1, p, cv) for b in range(1, nb) for p in chord]
            else:  # arpeggio on the subdivision
                steps = nb * sub
                for s in range(steps):
                    notes.append((start + s / sub, 1.0 / sub, 1, chord[s % 3] + 12 * ((s // 3) % 2), cv))
            # melody: a walk on the scale, not in the intro's first bars or the outro's last
            if kind in ("verse", "chorus", "halftime") and rng.random() < 0.85:
                pos, deg_m = 0.0, int(rng.integers(0, 7))
                while pos < nb:
                    length = float(rng.choice([0.5, 0.5, 1.0, 1.0, 1.5, 2.0]) if sub == 2 else
                                   rng.choice([1 / 3, 2 / 3, 1.0, 1.0, 2.0]))
                    if rng.random() < 0.8:
                        deg_m = int(np.clip(deg_m + rng.integers(-2, 3), -3, 10))
                        pitch = 60 + key + scale[deg_m % 7] + 12 * (deg_m // 7)
                        notes.append((start + pos, min(length, nb - pos) * 0.9, 2, pitch, vel + 5))
                    pos += length
        start += nb

    mid = write_song(rng, bars, beat_bpm, compound, [inst["bass"], inst["chords"], inst["lead"]], inst["kit"],
                     notes, swing, jitter)
    desc = {"meter": meter_kind, "bpm": round(bpm, 2), "swing": round(swing, 3), "sections": sections,
            "instruments": inst, "chords": str(chord_style), "bass": str(bass_style), "groove": groove,
            "drum_patterns": bool(use_pattern), "ritardando_beats": n_rit, "seconds": float(sec[total - 1])}
    return mid, desc


def write_song(rng: np.random.Generator, bars, beat_bpm, compound: bool, programs, kit: int, notes, swing: float,
               jitter: float) -> mido.MidiFile:
    """A composed song as a MIDI file: a tempo at every beat, a time signature at every change of bar length.

    Parameters
    ----------
    rng : numpy Generator
        Draws the timing jitter and velocity noise of the notes.
    bars : list of [beats in bar, section kind, last bar of its section]
    beat_bpm : ndarray of float, shape (n_beats,)
        Tempo of every beat, BPM.
    compound : bool
        The beat is a dotted quarter (6/8, 12/8 bars) rather than a quarter.
    programs : list of int
        GM program of channels 0, 1, ...; each channel gets its own track (the drums, channel 9, share
        track 0).
    kit : int
        GM percussion kit (program on channel 9).
    notes : list of (start in beats, length in beats, channel, pitch, velocity)
    swing : float
        Where the off-beat eighth falls within the beat (0.5 = straight; only without compound beats).
    jitter : float
        Timing noise of the pitched parts, seconds (standard deviation).
    """
    quarters_per_beat = 1.5 if compound else 1.0
    sub = 3 if compound else 2

    def swung(pos):
        frac = pos % 1.0
        return pos - frac + (swing * 2 * frac if frac <= 0.5 else swing + (frac - 0.5) * 2 * (1 - swing)) \
            if sub == 2 else pos

    mid = mido.MidiFile(ticks_per_beat=TPB)
    meta, tracks = mido.MidiTrack(), [mido.MidiTrack() for _ in programs]
    mid.tracks.append(meta)
    ev = []  # (tick, order, track index (-1 = meta), message)
    beat_ticks = int(round(TPB * quarters_per_beat))
    tick, prev_len = 0, None
    b_index = 0
    for nb, _, _ in bars:
        if nb != prev_len:
            num, den = (nb * 3, 8) if compound else (nb, 4)
            ev.append((tick, 0, -1, mido.MetaMessage("time_signature", numerator=num, denominator=den)))
            prev_len = nb
        for _ in range(nb):
            us = int(round(60e6 / beat_bpm[b_index] / quarters_per_beat))
            ev.append((tick, 1, -1, mido.MetaMessage("set_tempo", tempo=us)))
            tick += beat_ticks
            b_index += 1
    for ch, p in enumerate(programs):
        ev.append((0, 2, ch, mido.Message("program_change", channel=ch, program=p)))
    ev.append((0, 2, 0, mido.Message("program_change", channel=9, program=kit)))
    sec_per_beat = 60.0 / np.mean(beat_bpm)
    for pos, length, ch, pitch, v in notes:
        p = swung(pos) if ch != 9 else pos
        p += rng.normal(0, jitter / sec_per_beat) if ch != 9 else 0.0
        t0 = max(0, int(round(p * beat_ticks)))
        t1 = max(t0 + 1, int(round((p + length) * beat_ticks)))
        tr = 0 if ch == 9 else ch
        v = int(np.clip(v + rng.integers(-8, 9), 1, 127))
        ev.append((t0, 4, tr, mido.Message("note_on", channel=ch, note=int(pitch), velocity=v)))
        ev.append((t1, 3, tr, mido.Message("note_off", channel=ch, note=int(pitch), velocity=0)))
    ev.append((tick, 5, -1, mido.MetaMessage("end_of_track")))
    ev.sort(key=lambda e: (e[0], e[1]))
    last = {k: 0 for k in range(-1, len(programs))}
    for t, _, tr, msg in ev:
        target = meta if tr == -1 else tracks[tr]
        if msg.type == "end_of_track":
            continue
        target.append(msg.copy(time=t - last[tr]))
        last[tr] = t
    mid.tracks.extend(tracks)
    return mid
