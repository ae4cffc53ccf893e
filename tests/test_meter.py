"""Bar phase: which beat is beat 1 (music/meter.py), on cues built to a pattern and on a real jazz song."""

from __future__ import annotations

import numpy as np
import pytest

from gpchoreo.io.audio import load_audio
from gpchoreo.music.beatgrid import read_grid
from gpchoreo.music import meter as M
from gpchoreo.music.meter import (_change, _per_beat_chroma, bar_novelty, bar_unity, beat_sync, infer_meter_phase,
                                  pushed_change)
from gpchoreo.music.tracking import track_beats

from conftest import DATA


def _sync(pattern: dict, n_bars: int = 40, seed: int = 0) -> dict:
    """Per-beat cues repeating ``pattern`` (cue -> per-position values) bar after bar, plus a little noise."""
    rng = np.random.default_rng(seed)
    keys = ("low", "high", "onset", "change", "bass_change", "change_pushed", "bass_change_pushed", "loud")
    out = {}
    for k in keys:
        # a pushed reading not given is the on-the-beat one (no pushes in the pattern)
        default = pattern.get(k.replace("_pushed", ""), [0.0] * len(pattern["low"]))
        per_bar = np.asarray(pattern.get(k, default), dtype=float)
        out[k] = np.tile(per_bar, n_bars) + 0.05 * rng.standard_normal(per_bar.size * n_bars)
    n = out["low"].size
    out["chroma"] = np.tile(np.eye(12)[0], (n, 1))  # one chord all song: no bar-level harmony cue
    out["bass_chroma"] = out["chroma"].copy()
    return out


def test_backbeat_snare_is_not_beat_one():
    """A jazz or latin backbeat (the shape of "Vibe Ace" in the TUNE part, per beat of madmom's bar): the
    kick a little stronger on 1, the snare or ride on 2 and 4 (so the full-band onset peaks there), and
    the chords, pushed early as players do, changing on 4 even more than on 1. The chord changes and the
    loud onsets on 4 once put the bar line there; the sounds above the bass must count against it."""
    choice = infer_meter_phase(_sync({
        "low": [0.3, -0.1, -0.15, 0.0],
        "high": [-0.2, 0.55, -0.9, 0.6],
        "onset": [-0.2, 0.55, -0.9, 0.6],
        "change": [0.3, -0.45, -0.4, 0.55],
        "bass_change": [0.3, -0.6, -0.3, 0.6],
    }), meter=4)
    assert choice.phase in (0, 2), choice.phase_scores
    assert choice.phase == 0, choice.phase_scores  # the kick and the harmony decide 1 against 3


def test_waltz_chords_on_two_and_three():
    """Oom-pah-pah: the bass on 1, the chords (upper bands, louder onsets) on 2 and 3."""
    choice = infer_meter_phase(_sync({
        "low": [1.5, 0.2, 0.2],
        "high": [0.3, 1.2, 1.2],
        "onset": [0.5, 1.1, 1.1],
        "change": [0.6, 0.1, 0.1],
    }), meter=3)
    assert choice.phase == 0, choice.phase_scores


def test_jazz_bar_lines_on_madmoms_beat_one():
    """Kevin MacLeod's "Vibe Ace" (TUNE part of benchmarks/beats.py): its ride and snare sit on 2 and 4
    and its chords change on 4 as often as on 1 (anticipated); the bar lines used to land on beat 4
    (downbeat F 0.000 against madmom's grid), one beat early."""
    mir_eval = pytest.importorskip("mir_eval")
    y, sr = load_audio(DATA / "songs_more/vibe_ace.ogg")
    est = track_beats(y, sr)
    ref = read_grid(DATA / "reference_beats/songs_more__vibe_ace.beats")
    assert est.meter == 4
    assert mir_eval.beat.f_measure(ref.downbeats, est.downbeats) >= 0.8


def _bar_chords(n_beats: int, beat_frames: int, push: int) -> tuple[np.ndarray, np.ndarray]:
    """Frame chroma (12, n) of a chord per 4-beat bar (roots C, F, G, A, ...), each arriving ``push``
    frames before its bar line, and the beat frames (n_beats,)."""
    idx = np.arange(n_beats) * beat_frames + 40
    n = idx[-1] + beat_frames
    roots = [0, 5, 7, 9]
    chroma = np.zeros((12, n))
    for b in range(0, n_beats, 4):
        start = max(0, idx[b] - push)
        end = idx[b + 4] - push if b + 4 < n_beats else n
        chroma[roots[(b // 4) % 4], start:end] = 1.0
    return chroma, idx


def test_pushed_change_belongs_to_the_beat_it_anticipates():
    """A chord change half a beat (or less) before the bar line shows in full on the bar line and not on
    the beat before; the beat-to-beat change splits it between the two. A change on the beat shows on it."""
    beat = 20
    for push in (beat // 2, beat // 4, 0):
        chroma, idx = _bar_chords(32, beat, push)
        got = pushed_change(chroma, idx)
        on_bar = got[4::4]
        assert np.all(on_bar > 0.9), (push, on_bar)
        assert np.all(np.delete(got, np.arange(0, 32, 4)) < 1e-9), push
    chroma, idx = _bar_chords(32, beat, beat // 2)
    plain = _change(_per_beat_chroma(chroma, np.concatenate([idx, [chroma.shape[1]]])))
    assert np.all(plain[4::4] < 0.5) and np.all(plain[7:28:4] > 0.1)  # split between beat 4 and beat 1


class _Frames:
    """The frame features beat_sync reads, made by hand (100 frames per second)."""

    def __init__(self, chroma, bass, low):
        n = chroma.shape[1]
        self.fps, self.chroma, self.bass, self.low = 100.0, chroma, bass, low
        self.onset = self.high = np.zeros(n)
        self.rms = np.zeros(n)


def test_pushed_bass_and_chords_put_the_bar_line_after_the_push():
    """Bass and chords that change half a beat before every bar line, over a kick that is as strong on
    every beat: the bar line is the beat the change anticipates (position 0), not the beat before it."""
    beat = 20
    chroma, idx = _bar_chords(64, beat, beat // 2)
    low = np.zeros(chroma.shape[1])
    low[idx] = 1.0
    sync = beat_sync(_Frames(chroma, chroma, low), idx / 100.0)
    choice = infer_meter_phase(sync, meter=4)
    assert choice.phase % 2 == 0, choice.phase_scores
    assert choice.phase_scores[0] > choice.phase_scores[3] + 0.3, choice.phase_scores



def _chords(per_bar: list, n_bars: int, shift: int = 0) -> np.ndarray:
    """(n_bars * len(per_bar[0]), 12) unit beat chroma: bar k plays the roots ``per_bar[k % len]`` beat by beat,
    the whole sequence moved ``shift`` beats later (the first beats then repeat the end)."""
    beats = np.concatenate([np.asarray(per_bar[k % len(per_bar)]) for k in range(n_bars)])
    return np.eye(12)[np.roll(beats, shift)] + 0.0


def test_bar_unity_is_highest_on_the_bar_that_holds_one_chord():
    """One chord per 4-beat bar: the window from beat 1 holds one chord (1.0), a window from any other
    beat mixes two (|3 a + b| / 4 = 0.79 for two orthogonal chords); the windows past the end are neutral."""
    cn = _chords([[0] * 4, [5] * 4, [7] * 4], 12)
    u = bar_unity(cn, 4)
    inner = np.arange(cn.shape[0] - 3)
    assert np.allclose(u[inner[inner % 4 == 0]], 1.0)
    assert np.allclose(u[inner[inner % 4 != 0]], [np.sqrt(10) / 4 if i % 4 in (1, 3) else np.sqrt(8) / 4
                                                  for i in inner[inner % 4 != 0]])
    assert np.allclose(u[-3:], u[inner].mean())
    assert np.all(bar_unity(cn[:4], 4) == 0)  # no whole window to compare: no cue


def test_bar_unity_decides_when_the_beat_cues_tie():
    """Every beat-level cue is the same on beats 1 and 2 (kick, snare, loudness, beat-to-beat changes: a
    pattern that cannot tell them apart, plus a little noise), while the chords and the bass notes hold for a
    bar that starts on beat 1 (position 0). The bar-level cue must put the bar line there, for every seed
    (without it the choice between 1 and 2 is a coin toss)."""
    tie = {k: [1.0, 1.0, 0.0, 0.0] for k in ("low", "onset", "change", "bass_change", "loud")}
    tie["high"] = [0.0, 0.0, 1.0, 1.0]
    assert M.BAR_WEIGHT > 0
    for seed in range(8):
        sync = _sync(tie, n_bars=24, seed=seed)
        roots = np.random.default_rng(seed).permutation(12)[:6]
        sync["chroma"] = _chords([[r] * 4 for r in roots], 24)
        sync["bass_chroma"] = _chords([[r] * 4 for r in roots[::-1]], 24)
        assert infer_meter_phase(sync, meter=4).phase == 0, seed


def test_beat_cues_are_not_overruled_by_the_two_bar_change():
    """Kick and bass-note change on 1, the backbeat above the bass on 2 and 4, chords every two beats in a
    two-bar progression that restarts on beat 3 (so the two-bar harmony change, bar_novelty, peaks there).
    The beat cues say beat 1; the two-bar change used to overrule them and put the bar lines half a bar off
    (as on 9 of 41 excerpts of the TUNE songs)."""
    sync = _sync({"low": [1.0, 0.0, 0.4, 0.0], "high": [0.0, 1.0, 0.0, 1.0], "onset": [0.5, 1.0, 0.2, 1.0],
                  "change": [0.8, 0.0, 0.6, 0.0], "bass_change": [0.8, 0.0, 0.6, 0.0]}, n_bars=24)
    sync["chroma"] = _chords([[0, 0, 5, 5, 7, 7, 0, 0, 9, 9, 5, 5, 7, 7, 7, 7]], 6, shift=2)
    nov = bar_novelty(sync["chroma"], 4)
    inner = np.arange(16, nov.size - 16)
    assert nov[inner[inner % 4 == 2]].mean() > nov[inner[inner % 4 == 0]].mean()  # the old rule's pick: 3
    assert infer_meter_phase(sync, meter=4).phase == 0
