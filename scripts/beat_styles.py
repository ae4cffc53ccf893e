"""Composed songs in named styles whose metrical hierarchy is audible (issue 21, data v2).

Used by ``scripts/make_beat_data.py --recipe 2``. Needs ``mido`` (the ``train`` extra).

The first set's songs (:func:`beat_arrange.compose`) put Groove drums, a bass line and chords on the grid, but
little in them says which onsets are beats and which are beat 1: the network learnt an onset detector. Real
music marks the levels by the way it is arranged, and the songs here do the same, per style:

- the **beat** by the bass and kick on the strong beats, the backbeat snare, the oom-pah-pah of a waltz, a
  cowbell or guiro on the quarters, a walking bass, while hats, shakers, arpeggios and melodies fill the
  subdivisions (so a slow song with busy eighths still has its beat at the quarter);
- **beat 1** by the chord changes (on downbeats, sometimes on beat 3 too), the bass root, accents,
  crashes at section starts, fills that end at a bar line, and melodies that land on it;
- and the things that break it in real songs: drumless intros, breaks and stop-time bars (harmony alone, or a
  hit on beat 1), half-time bridges, an inserted short bar, ritardandi, tempo jumps between sections.

Patterns are strings, one character per step of the bar (``steps`` per beat): ``X`` accent, ``x`` normal,
``o`` soft, ``g`` ghost, ``.`` rest. Bass strings use ``R`` / ``r`` (root, accented / not), ``5`` (fifth),
``8`` (octave), ``w`` (a walking tone: a chord tone or a step towards the next root), ``-`` (hold), ``.``.
Chord strings use ``C`` / ``c`` (the chord), ``a`` (one arpeggio tone, cycling), ``-`` and ``.``.
"""

from __future__ import annotations

from dataclasses import replace

import mido
import numpy as np

from beat_arrange import (CRASH, HAT, KICK, KITS, MAJOR, MINOR, OPEN_HAT, PROGRESSIONS, RIDE, SIDE, SNARE,
                          TOM_HI, TOM_LO, TOM_MID, TempoFeel, bars_and_tempo, fit_bars, ritardando, write_song)

PEDAL_HAT, TAMB, COWBELL, CLAVES, SHAKER, GUIRO_S, GUIRO_L = 44, 54, 56, 75, 70, 73, 74
CONGA_HI, CONGA_OPEN, CONGA_LO, BONGO_HI, BONGO_LO, RIM, BRUSH = 62, 63, 64, 60, 61, 37, 40
VEL = {"X": 115, "x": 88, "o": 62, "g": 38}

# Each style: meter (beats per bar), steps per beat, compound (6/8, 12/8: the beat is a dotted quarter),
# bpm range (of the beat), drum kits (lists of {pitch: pattern}, one drawn per song), a groove style
# from the Groove MIDI Dataset to use instead of the pattern sometimes, bass and chord patterns, harmonic
# rhythm (bars per chord; 0.5 = a change on beat 3 too), GM programs, weight in the set.
STYLES = {
    "pop": dict(meter=4, steps=4, bpm=(72, 150), drums=[
        {KICK: "X.......X.x.....", SNARE: "....X.......X...", HAT: "x.o.x.o.x.o.x.o."},
        {KICK: "X......xX.......", SNARE: "....X.......X...", HAT: "xoxoxoxoxoxoxoxo"},
        {KICK: "X...X...X...X...", SNARE: "....X.......X...", OPEN_HAT: "..x...x...x...x."},
        {KICK: "X.....x...X.....", SNARE: "....X.......X..g", HAT: "x.x.x.x.x.x.x.x.", TAMB: "....x.......x..."}],
        groove=("rock", "pop", "soul", "funk", "dance", "punk"), bass=["R.r.r.r.R.r.r.r.", "R.......5.......",
        "R..r..r.R.......", "R-------r-------", "R.8.r.8.R.8.r.8."], chords=["C---------------",
        "c...c...c...c...", "..c...c...c...c.", "C-----c-c-----c-", "a.a.a.a.a.a.a.a."], rhythm=(1, 1, 2, 0.5),
        bass_prog=[33, 34, 35, 38, 39, 36], chord_prog=[0, 1, 4, 5, 16, 18, 24, 25, 27, 29, 30, 48, 50, 61, 81],
        lead_prog=[73, 65, 80, 81, 56, 0, 11, 54, 85, 22], weight=0.17),
    "ballad": dict(meter=4, steps=4, bpm=(55, 88), drums=[
        {KICK: "X.........x.....", SIDE: "....x.......x...", HAT: "o.o.o.o.o.o.o.o."},
        {KICK: "X.......X.......", SNARE: "....X.......X...", HAT: "ogogogogogogogog"},
        {KICK: "X..x....X.......", SNARE: "....X.......X...", RIDE: "x.o.x.o.x.o.x.o."}],
        groove=("soul", "pop", "rock"), bass=["R---------------", "R-------r-------", "R-----5.r-------",
        "R.......5...8..."], chords=["a.a.a.a.a.a.a.a.", "aaaaaaaaaaaaaaaa", "C---------------",
        "C-------c-------", "a..a..a.a..a..a."], rhythm=(1, 1, 0.5), bass_prog=[32, 33, 0, 42, 35],
        chord_prog=[0, 1, 4, 2, 48, 49, 89, 24, 46, 88], lead_prog=[0, 40, 73, 71, 68, 52, 41, 65], weight=0.07),
    "disco": dict(meter=4, steps=4, bpm=(108, 132), drums=[
        {KICK: "X...X...X...X...", SNARE: "....X.......X...", OPEN_HAT: "..x...x...x...x.", HAT: "x.o.x.o.x.o.x.o."},
        {KICK: "X...X...X...X...", SNARE: "....X.......X...", HAT: "xxxxxxxxxxxxxxxx"}],
        groove=("dance", "funk"), bass=["R.8.r.8.r.8.r.8.", ".8.8.8.8.8.8.8.8", "R..rr..rR..rr..r"],
        chords=["..c...c...c...c.", "c.c..c.c..c.c...", "C---------------"], rhythm=(1, 2),
        bass_prog=[38, 39, 33, 36], chord_prog=[4, 5, 27, 28, 48, 50, 61, 62, 81], lead_prog=[80, 81, 62, 56, 11],
        weight=0.04),
    "swing": dict(meter=4, steps=3, bpm=(90, 215), drums=[
        {RIDE: "x..x.xx..x.x", PEDAL_HAT: "...x.....x..", KICK: "o..o..o..o.."},
        {RIDE: "x..x.xx..x.x", PEDAL_HAT: "...x.....x..", SNARE: "..g.....g..g"},
        {BRUSH: "x.ox.ox.ox.o", PEDAL_HAT: "...x.....x..", KICK: "o.....o....."}],
        groove=("jazz",), bass=["R..w..w..w..", "R..w..r..w..",
        "R.....5....."], chords=["c....c......", "..c..c...c..", "c.....c.....", ".....c.....c"],
        rhythm=(1, 1, 0.5), bass_prog=[32, 33], chord_prog=[0, 4, 26, 11, 1, 66, 64, 56],
        lead_prog=[66, 65, 56, 57, 64, 11, 71, 26], weight=0.08),
    "shuffle": dict(meter=4, steps=3, bpm=(80, 140), drums=[
        {KICK: "X.....X.....", SNARE: "...X.....X..", HAT: "x.ox.ox.ox.o"},
        {KICK: "X..x..X.....", SNARE: "...X.....X..", RIDE: "x.ox.ox.ox.o"}],
        groove=("blues", "neworleans"), bass=["R.r5.r8.r5.r", "R.5R.58.5R.5"], chords=["c.cc.cc.cc.c",
        "...c.....c.."], rhythm=(1, 2), bass_prog=[33, 34, 32], chord_prog=[0, 16, 17, 29, 27, 4],
        lead_prog=[22, 29, 30, 65, 56, 66], weight=0.04),
    "waltz": dict(meter=3, steps=2, bpm=(78, 200), drums=[{}, {}, {KICK: "X.....", SNARE: "..o.o.", HAT: "..x.x."},
        {KICK: "X.....", BRUSH: "..x.x.", PEDAL_HAT: "..o.o."}, {KICK: "X.....", HAT: "x.x.x.", SIDE: "..x.x."}],
        groove=(), bass=["R-....", "R.....", "R...5.", "R-5-r-"], chords=["..c.c.", "..c-c-", "a.a.a.",
        "..cccc", "C-----"], rhythm=(1, 1, 2), bass_prog=[32, 33, 43, 42, 58, 70, 0],
        chord_prog=[0, 48, 49, 21, 23, 1, 4, 46, 24, 61, 68], lead_prog=[40, 41, 73, 71, 0, 68, 21, 56, 46, 11],
        weight=0.18),
    "jazzwaltz": dict(meter=3, steps=3, bpm=(110, 200), drums=[
        {RIDE: "x..x.xx..", PEDAL_HAT: "...x..x..", KICK: "o........"},
        {BRUSH: "x.ox.ox.o", PEDAL_HAT: "...x..x.."}], groove=(), bass=["R..w..w..", "R.....5.."],
        chords=["...c..c..", "c.....c..", "...c....."], rhythm=(1, 2), bass_prog=[32, 33],
        chord_prog=[0, 4, 11, 26, 1], lead_prog=[66, 65, 56, 73, 11, 0], weight=0.05),
    "folkwaltz": dict(meter=3, steps=2, bpm=(90, 190), drums=[{KICK: "X.....", SNARE: "..x.x.", HAT: "x.x.x."},
        {}, {TAMB: "..x.x."}], groove=(), bass=["R...5.", "R.5.8.", "R....."], chords=["..c.c.", "c.c.c.",
        "a.aaa."], rhythm=(1, 1, 2), bass_prog=[32, 33, 43], chord_prog=[24, 25, 21, 105, 22, 23],
        lead_prog=[40, 73, 22, 110, 41, 71], weight=0.06),
    "classical3": dict(meter=3, steps=4, bpm=(70, 175), drums=[{}], groove=(), bass=["R-----------",
        "R...........", "R-------5---"], chords=["....c...c...", "a.a.a.a.a.a.", "aaaaaaaaaaaa", "....c-c-c-c-"],
        rhythm=(1, 1, 2), bass_prog=[0, 1, 42, 43, 6, 19], chord_prog=[0, 1, 6, 48, 49, 19, 46],
        lead_prog=[40, 41, 73, 71, 68, 0, 69], weight=0.07),
    "classical4": dict(meter=4, steps=4, bpm=(60, 170), drums=[{}], groove=(), bass=["R---------------",
        "R.......5.......", "R...r...R...r..."], chords=["a.a.a.a.a.a.a.a.", "aaaaaaaaaaaaaaaa", "....c...c...c...",
        "C-------c-------"], rhythm=(1, 0.5, 2), bass_prog=[0, 1, 42, 43, 6, 19],
        chord_prog=[0, 1, 6, 48, 49, 19, 46], lead_prog=[40, 41, 73, 71, 68, 0, 69], weight=0.04),
    "ballad68": dict(meter=2, steps=3, bpm=(42, 92), compound=True, drums=[{},
        {KICK: "X.....", SIDE: "...x..", HAT: "xoxxox"}, {KICK: "X..o..", SNARE: "...X..", RIDE: "x.xx.x"}],
        groove=(), bass=["R-----", "R..5..", "R-.r-."], chords=["aaaaaa", "a.aa.a", "c-.c-.", "C-----"],
        rhythm=(1, 1, 2), bass_prog=[32, 33, 0, 42], chord_prog=[0, 4, 24, 25, 48, 89, 46],
        lead_prog=[73, 40, 71, 0, 65, 22], weight=0.07),
    "blues128": dict(meter=4, steps=3, bpm=(48, 84), compound=True, drums=[
        {KICK: "X.....X.....", SNARE: "...X.....X..", HAT: "xxxxxxxxxxxx"},
        {KICK: "X..o..X.....", SNARE: "...X.....X..", RIDE: "xoxxoxxoxxox"}, {}],
        groove=(), bass=["R.5R.58.5R.5", "R.....r.....", "R..5..8..5.."], chords=["cccccccccccc", "aaaaaaaaaaaa",
        "C-----------"], rhythm=(1, 1, 2), bass_prog=[32, 33, 0], chord_prog=[0, 16, 4, 48, 52, 27],
        lead_prog=[22, 65, 66, 56, 29, 52], weight=0.04),
    "rumba": dict(meter=4, steps=4, bpm=(88, 112), drums=[
        {CONGA_LO: "...........X..x.", CONGA_HI: "....o.......o...", SHAKER: "xoxoxoxoxoxoxoxo", CLAVES: "x..x..x...x.x..."},
        {KICK: "X.......X.......", SHAKER: "xoxoxoxoxoxoxoxo", CONGA_OPEN: "......x.....x.x.", CLAVES: "..x.x...x..x..x."},
        {KICK: "X.......X.......", BONGO_HI: "x.o.x.o.x.o.x.o.", CONGA_LO: "............X.x.", COWBELL: "x...x...x...x..."}],
        groove=("latin", "afrocuban"), bass=["R.....r.R.......", "R.......5.......", "......r.....r...",
        "R..r....5..r...."], chords=["C-------c-------", "..c..c....c..c..", "a.a.a.a.a.a.a.a.", "C---------------"],
        rhythm=(1, 2), bass_prog=[32, 33, 35], chord_prog=[24, 25, 0, 48, 49, 21, 4],
        lead_prog=[24, 73, 65, 40, 56, 71, 22], weight=0.07),
    "chacha": dict(meter=4, steps=4, bpm=(108, 132), drums=[
        {COWBELL: "X...x...X...x...", GUIRO_L: "x...x...x...x...", CONGA_LO: "............x.x.", KICK: "X.......X......."},
        {COWBELL: "X...x...X...x...", CONGA_HI: "....o.......o.o.", CONGA_OPEN: "............x.x.", SHAKER: "x.x.x.x.x.x.x.x."},
        {KICK: "X...X...X...X...", SNARE: "....x.......x.x.", HAT: "x.x.x.x.x.x.x.x.", COWBELL: "X...x...X...x..."}],
        groove=("latin",), bass=["R.......r.......", "R.....r.r.......", "R...r...R...r.r."],
        chords=["c.c..c.c..c.c...", "C---------------", "..c...c...c.c..."], rhythm=(1, 2),
        bass_prog=[32, 33, 38], chord_prog=[0, 4, 16, 61, 62, 21], lead_prog=[56, 73, 65, 61, 40, 81], weight=0.05),
    "tango": dict(meter=4, steps=4, bpm=(112, 136), drums=[{}, {KICK: "X...x...X...x...", SNARE: "............x.x."},
        {SNARE: "X...x...X...xxx."}], groove=(), bass=["R...r...R...r...", "R..r..r.R.......", "R...5...R...5..r"],
        chords=["C...c...C...c...", "C..c..c.C...c...", "C...c...C...c.cc"], rhythm=(1, 1, 2),
        bass_prog=[32, 33, 43, 42], chord_prog=[21, 23, 0, 48, 49, 45], lead_prog=[40, 41, 21, 73, 68, 110],
        weight=0.05),
    "twobeat": dict(meter=4, steps=3, bpm=(100, 210), drums=[
        {KICK: "X.....X.....", SNARE: "...x.....x..", BRUSH: "x.ox.ox.ox.o"},
        {KICK: "X.....X.....", SNARE: "...X.....X..", HAT: "x..x..x..x.."}],
        groove=("jazz",), bass=["R.....5.....", "R.....r.....", "R..w..5..w.."], chords=["...c.....c..",
        "c..c..c..c.."], rhythm=(1, 1, 0.5), bass_prog=[32, 33, 58], chord_prog=[0, 4, 26, 56, 61, 65],
        lead_prog=[56, 57, 65, 66, 73, 71], weight=0.05),
}
#: The styled songs' bars and tempo: fewer inserted short bars than the first set's (none in compound meter),
#: gentler jumps, a shorter ritardando.
FEEL_V2 = TempoFeel(short_bar=0.08, drift=0.05, jump=0.07, jump_range=(0.88, 1.14), jump_limits=(0.92, 1.08),
                    rit=0.45, rit_beats=(3, 10))
FEEL_V2_COMPOUND = replace(FEEL_V2, short_bar=0.0)
#: The swing given to write_song: straight. A style swings by its triplet steps (``steps=3`` puts the off-beat
#: on the beat's last third); write_song's swing moves straight eighths, and would bend those triplets.
STRAIGHT = 0.5
TRIPLE = {k for k, s in STYLES.items() if s["meter"] == 3 or s.get("compound")}


def _hits(pattern: str, steps: int):
    """(position in beats, velocity) of every non-rest step of a pattern string."""
    return [(i / steps, VEL[ch]) for i, ch in enumerate(pattern) if ch in VEL]


def _notes_of(pattern: str, steps: int, nb: int):
    """(position, length in beats, char) of a tonal pattern: each note lasts until the next one or its holds."""
    out = []
    n = min(len(pattern), nb * steps)
    for i in range(n):
        ch = pattern[i]
        if ch in "-.":
            continue
        j = i + 1
        while j < n and pattern[j] == "-":
            j += 1
        out.append((i / steps, (j - i) / steps, ch))
    return out


def _sections(rng, style):
    """[(kind, n_bars)]: intro, verse/chorus pairs, breaks, bridges, stop-time bars, an outro."""
    out = [("intro", int(rng.choice([2, 4, 4, 8])))]
    for _ in range(int(rng.integers(2, 4))):
        out += [("verse", int(rng.choice([8, 8, 16]))), ("chorus", int(rng.choice([4, 8, 8])))]
        r = rng.random()
        if r < 0.25:
            out.append(("break", int(rng.choice([1, 2, 4]))))
        elif r < 0.45:
            out.append(("bridge", int(rng.choice([4, 8]))))
        elif r < 0.55:
            out.append(("stop", int(rng.choice([2, 4]))))
    out.append(("outro", int(rng.choice([2, 4, 4]))))
    return out


def compose_styled(rng: np.random.Generator, grooves, groove_index: dict, groove_fills: list[int],
                   max_seconds: float = 180.0, style: str | None = None) -> tuple[mido.MidiFile, dict]:
    """A song in one of :data:`STYLES`, its MIDI file and a description of what was drawn.

    Parameters
    ----------
    rng : numpy Generator
    grooves : beat_arrange.Grooves
        The Groove MIDI Dataset's 4/4 performances.
    groove_index : dict of str -> list of int
        Indices of ``grooves`` per Groove style (``rock``, ``jazz``, ...).
    groove_fills : list of int
        Indices of fill performances.
    max_seconds : float
        The song stops at the last whole bar before this.
    style : str, optional
        Drawn by the styles' weights when None.
    """
    names = sorted(STYLES)
    if style is None:
        w = np.array([STYLES[n]["weight"] for n in names])
        style = names[int(rng.choice(len(names), p=w / w.sum()))]
    st = STYLES[style]
    meter, steps, compound = st["meter"], st["steps"], bool(st.get("compound"))
    bpm = float(np.exp(rng.uniform(np.log(st["bpm"][0]), np.log(st["bpm"][1]))))
    sections = _sections(rng, style)
    # tempo per beat: a drift, rarely a jump at a section change, sometimes a ritardando or a fermata-like end
    feel = FEEL_V2_COMPOUND if compound else FEEL_V2
    bars, beat_bpm = bars_and_tempo(rng, sections, meter, bpm, st["bpm"], feel)
    if style.startswith("classical") or rng.random() < 0.15:  # rubato: a slow wander of the tempo
        wander = np.cumsum(rng.normal(0, 0.012, len(beat_bpm)))
        beat_bpm *= np.exp(np.clip(wander - np.linspace(0, wander[-1], len(beat_bpm)), -0.12, 0.12))
    n_rit = ritardando(rng, beat_bpm, feel)
    bars, beat_bpm = fit_bars(bars, beat_bpm, max_seconds)

    key = int(rng.integers(0, 12))
    scale = MAJOR if rng.random() < 0.6 else MINOR
    prog = PROGRESSIONS[int(rng.integers(len(PROGRESSIONS)))]
    bridge_prog = PROGRESSIONS[int(rng.integers(len(PROGRESSIONS)))]
    rhythm = float(rng.choice(st["rhythm"]))
    kit_i = int(rng.integers(len(st["drums"])))
    kit = st["drums"][kit_i]
    groove_styles = [g for g in st["groove"] if groove_index.get(g)]
    use_groove = bool(groove_styles) and not compound and meter == 4 and rng.random() < 0.5
    gbars = grooves.bars(int(rng.choice(groove_index[str(rng.choice(groove_styles))]))) if use_groove else []
    use_groove = bool(gbars)
    bass_pat = str(rng.choice(st["bass"]))
    chord_pat = str(rng.choice(st["chords"]))
    chorus_chord = str(rng.choice(st["chords"]))
    inst = {"bass": int(rng.choice(st["bass_prog"])), "chords": int(rng.choice(st["chord_prog"])),
            "lead": int(rng.choice(st["lead_prog"])), "pad": int(rng.choice([48, 49, 50, 52, 88, 89, 91, 19])),
            "kit": int(rng.choice(KITS))}
    mix = {"drums": float(rng.uniform(0.45, 1.1)), "bass": float(rng.uniform(0.5, 1.1)),
           "chords": float(rng.uniform(0.45, 1.0)), "lead": float(rng.uniform(0.4, 1.05)),
           "pad": float(rng.uniform(0.3, 0.8))}
    has_drums = bool(kit) or use_groove
    drumless_intro = rng.random() < 0.6
    pad = rng.random() < 0.35
    accent_one = float(rng.uniform(1.0, 1.25))  # how much louder beat 1 is in bass and chords
    notes = []  # (start in beats, length in beats, channel, pitch, velocity)
    start, gi, arp_i = 0.0, int(rng.integers(0, max(1, len(gbars)))), 0
    for bi, (nb, kind, last) in enumerate(bars):
        p = bridge_prog if kind == "bridge" else prog
        chord_of = []  # (from beat, root, chord pitches)
        halves = [0] if rhythm >= 1 else [0, nb // 2] if nb >= 4 else [0]
        for h, hb in enumerate(halves):
            ci = (bi // int(rhythm)) if rhythm >= 1 else 2 * bi + h
            deg = p[ci % len(p)]
            if kind == "outro" and last:
                deg = 0
            triad = [scale[(deg + k) % 7] + 12 * ((deg + k) // 7) for k in (0, 2, 4)]
            chord_of.append((hb, 36 + key + scale[deg % 7], [48 + key + s for s in triad]))

        def chord_at(pos):
            return [c for c in chord_of if c[0] <= pos][-1]

        vel = float(rng.uniform(0.85, 1.1))
        drums = has_drums and kind not in ("break", "stop") and not (kind == "intro" and drumless_intro)
        harmony = kind != "break" or rng.random() < 0.7
        if kind == "stop":  # a tutti hit on beat 1 only
            _, root, chord = chord_of[0]
            notes += [(start, 0.5, 1, q, int(110 * mix["chords"])) for q in chord]
            notes.append((start, 0.5, 0, root, int(115 * mix["bass"])))
            if has_drums:
                notes += [(start, 0.25, 9, KICK, int(118 * mix["drums"])), (start, 0.25, 9, CRASH, 110)]
            start += nb
            continue
        if drums:
            if last and kind != "outro" and rng.random() < 0.55:  # a fill into the next bar line
                step = 1.0 / (3 if steps == 3 else 4)
                f0 = nb - (1 if rng.random() < 0.6 else 2)
                toms = [SNARE, TOM_HI, TOM_MID, TOM_LO]
                pat = [(float(q), int(rng.integers(70, 112)), toms[min(3, int(4 * (q - f0) / (nb - f0)))])
                       for q in np.arange(f0, nb - 1e-9, step)]
                pat = [(0.0, VEL["X"], KICK)] + pat
                notes += [(start + q, 0.2, 9, n, int(v * mix["drums"])) for q, v, n in pat]
            elif use_groove:
                g = gbars[gi % len(gbars)]
                if kind == "bridge" and rng.random() < 0.5:  # half time
                    g = [(2 * q - (nb if bi % 2 else 0), n, v) for q, n, v in g]
                    gi += bi % 2
                else:
                    gi += 1
                notes += [(start + q, 0.2, 9, n, int(v * mix["drums"])) for q, n, v in g if 0 <= q < nb]
            else:
                for pitch, pat in kit.items():
                    if kind == "verse" and pitch in (OPEN_HAT, RIDE) and rng.random() < 0.3:
                        continue
                    for q, v in _hits(pat, steps):
                        if q < nb:
                            notes.append((start + q, 0.2, 9, pitch, int(v * mix["drums"] * rng.uniform(0.85, 1.1))))
            if bi > 0 and bars[bi - 1][1] != kind:
                notes.append((start, 0.5, 9, CRASH, int(rng.integers(90, 120))))
        if not harmony:
            start += nb
            continue
        # bass
        bpat = bass_pat if kind != "intro" or rng.random() < 0.5 else "R" + "-" * (nb * steps - 1)
        for q, length, ch in _notes_of(bpat, steps, nb):
            _, root, chord = chord_at(q)
            nxt = chord_of[0][1] if bi + 1 >= len(bars) else root
            pitch = {"R": root, "r": root, "5": root + 7, "8": root + 12}.get(ch)
            if ch == "w":
                pitch = int(rng.choice([root + scale[2], root + 7, root + 9, nxt - 1, nxt + 2]))
            v = VEL["X" if ch == "R" else "x"] * vel * mix["bass"] * (accent_one if q == 0 else 1.0)
            notes.append((start + q, length * 0.92, 0, int(pitch), int(v)))
        # chords
        cpat = chorus_chord if kind == "chorus" else chord_pat
        if kind == "intro" and rng.random() < 0.5:
            cpat = "C" + "-" * (nb * steps - 1)  # a held chord on each downbeat
        for q, length, ch in _notes_of(cpat, steps, nb):
            _, _, chord = chord_at(q)
            v = (VEL["x"] if ch != "C" else VEL["X"]) * 0.8 * vel * mix["chords"] * (accent_one if q == 0 else 1.0)
            if ch == "a":
                tone = chord[arp_i % 3] + 12 * ((arp_i // 3) % 2)
                arp_i += 1
                notes.append((start + q, length * 0.95, 1, tone, int(v * (1.15 if q == 0 else 0.9))))
            else:
                notes += [(start + q, length * 0.9, 1, t, int(v)) for t in chord]
        if pad and kind in ("chorus", "bridge", "intro", "outro"):
            for hb, _, chord in chord_of:
                ln = (chord_of[1][0] if len(chord_of) > 1 and hb == 0 else nb) - hb
                notes += [(start + hb, ln * 0.98, 3, t + 12, int(70 * mix["pad"])) for t in chord]
        # melody: phrases that start on and land on strong beats
        if kind in ("verse", "chorus", "bridge") and rng.random() < 0.85:
            q, deg_m = 0.0, int(rng.integers(0, 7))
            lens = [0.5, 1.0, 1.0, 1.5, 2.0] if steps != 3 else [1 / 3, 2 / 3, 1.0, 1.0, 2.0]
            if meter == 3:
                lens = [1.0, 1.0, 2.0, 3.0, 0.5]
            while q < nb:
                length = float(rng.choice(lens))
                if q == 0 or rng.random() < 0.8:
                    deg_m = int(np.clip(deg_m + rng.integers(-2, 3), -3, 10))
                    if q == 0 and rng.random() < 0.6:  # beat 1: a chord tone
                        deg_m = int(np.clip(round(deg_m / 2) * 2, -3, 10))
                    pitch = 60 + key + scale[deg_m % 7] + 12 * (deg_m // 7)
                    v = (100 if q == 0 else 84) * mix["lead"]
                    notes.append((start + q, min(length, nb - q) * 0.9, 2, pitch, int(v)))
                q += length
        start += nb
    mid = write_song(rng, bars, beat_bpm, compound, [inst["bass"], inst["chords"], inst["lead"], inst["pad"]],
                     inst["kit"], notes, STRAIGHT, float(rng.uniform(0.0, 0.014)))
    desc = {"style": style, "meter": f"{meter * 3}/8" if compound else f"{meter}/4", "bpm": round(bpm, 2),
            "swing": STRAIGHT, "sections": sections, "instruments": inst, "mix": {k: round(v, 2)
            for k, v in mix.items()}, "kit_pattern": kit_i, "groove_drums": use_groove, "bass": bass_pat,
            "chords": chord_pat, "harmonic_rhythm": rhythm, "ritardando_beats": n_rit,
            "seconds": float(np.sum(60.0 / beat_bpm))}
    return mid, desc
