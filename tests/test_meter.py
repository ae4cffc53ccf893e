"""Bar phase: which beat is beat 1 (music/meter.py), on cues built to a pattern and on a real jazz song."""

from __future__ import annotations

import numpy as np
import pytest

from gpchoreo.io.audio import load_audio
from gpchoreo.music.beatgrid import read_grid
from gpchoreo.music.meter import infer_meter_phase
from gpchoreo.music.tracking import track_beats

from conftest import DATA


def _sync(pattern: dict, n_bars: int = 40, seed: int = 0) -> dict:
    """Per-beat cues repeating ``pattern`` (cue -> per-position values) bar after bar, plus a little noise."""
    rng = np.random.default_rng(seed)
    keys = ("low", "high", "onset", "change", "bass_change", "loud")
    out = {}
    for k in keys:
        per_bar = np.asarray(pattern.get(k, [0.0] * len(pattern["low"])), dtype=float)
        out[k] = np.tile(per_bar, n_bars) + 0.05 * rng.standard_normal(per_bar.size * n_bars)
    n = out["low"].size
    out["chroma"] = np.tile(np.eye(12)[0], (n, 1))  # one chord all song: no bar-level harmony cue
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
