"""The metrical level of the tempo (music/tempo.py, issue 9 session 6): a beat whose half-way points
recur is the beat, even above the prior's centre; the fastest regular pulse (eighth notes) is not."""

import numpy as np
import pytest

from gpchoreo.music import features, tempo
from gpchoreo.music.tempo import estimate_tempo

SR = 22050
FPS = SR / features.HOP


def _envelope(bpm, pattern, seconds=40.0, seed=0):
    """Onset envelope of pulses at ``bpm`` times ``len(pattern) / 2`` per minute: ``pattern`` gives the
    amplitudes of one two-beat cycle's pulses (so 2 entries: beats only, 4: beats and half-way points)."""
    rng = np.random.default_rng(seed)
    n = int(seconds * FPS)
    step = 60.0 / bpm * FPS * 2 / len(pattern)
    env = np.zeros(n)
    k = 0
    while k * step < n - 2:
        i = int(round(k * step))
        a = pattern[k % len(pattern)] * rng.uniform(0.9, 1.1)
        env[i] += a
        env[i + 1] += 0.5 * a
        k += 1
    return env + 0.05 * rng.random(n)


def _without_level_check(monkeypatch):
    monkeypatch.setattr(tempo, "SUBDIVISION", np.inf)


@pytest.mark.parametrize("seed", [0, 1])
def test_divided_fast_beat_is_not_halved(seed, monkeypatch):
    # 180 BPM: strong and weak beats (kick, snare) with eighth notes between them
    env = _envelope(180.0, [1.0, 0.35, 0.6, 0.35], seed=seed)
    assert estimate_tempo(env, FPS)[0] == pytest.approx(180.0, rel=0.02)
    _without_level_check(monkeypatch)
    assert estimate_tempo(env, FPS)[0] == pytest.approx(90.0, rel=0.02)  # the prior alone halves it


@pytest.mark.parametrize("seed", [0, 1])
def test_undivided_eighth_notes_stay_eighth_notes(seed):
    # 90 BPM with eighth notes and nothing faster: the eighths are the fastest pulse, not the beat
    env = _envelope(90.0, [1.0, 0.6, 0.8, 0.6], seed=seed)
    assert estimate_tempo(env, FPS)[0] == pytest.approx(90.0, rel=0.02)


def test_short_clip_keeps_the_prior_choice():
    # under ~12 s the check is not made (its long lags would be noise)
    env = _envelope(180.0, [1.0, 0.35, 0.6, 0.35], seconds=8.0)
    assert estimate_tempo(env, FPS)[0] == pytest.approx(90.0, rel=0.02)


def test_double_outside_the_range_is_not_taken():
    env = _envelope(180.0, [1.0, 0.35, 0.6, 0.35])
    assert estimate_tempo(env, FPS, bpm_range=(60.0, 150.0))[0] == pytest.approx(90.0, rel=0.02)


def test_a_divided_beat_above_200_bpm_is_reached():
    # the default range reaches madmom's top (215): a divided 208-BPM beat is not left at 104
    env = _envelope(208.0, [1.0, 0.35, 0.6, 0.35])
    assert tempo.BPM_RANGE[1] >= 208.0
    assert estimate_tempo(env, FPS)[0] == pytest.approx(208.0, rel=0.02)
