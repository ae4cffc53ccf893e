"""The second sign of music (held pitches, :mod:`gpchoreo.music.tonality`): a weakly periodic tonal
recording is danced with a warning, while noise, clicks, speech-like sound and a hum are still refused."""

import functools

import numpy as np
import pytest
from pathlib import Path

from gpchoreo.errors import NoBeatError
from gpchoreo.io.audio import load_audio
from gpchoreo.music.confidence import Z_REFUSE, doubt_warning
from gpchoreo.music.tonality import held_pitches, sounds_tonal
from gpchoreo.music.features import compute_features
from gpchoreo.music.tempo import estimate_tempo
from gpchoreo.music.tracking import confidence_of, track_beats

SR = 22050
DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def _tone(f0, n, rng):
    """A note with four decaying harmonics (random phases), n samples."""
    t = np.arange(n) / SR
    return sum(0.6 ** k * np.sin(2 * np.pi * f0 * (k + 1) * t + rng.uniform(0, 6.3)) for k in range(4))


@functools.lru_cache(maxsize=None)   # the same signals for several tests (read only)
def _legato(seconds=30.0, seed=0):
    """Chords and a melody with slow attacks and no drums, every duration random (rubato): tonal, with no
    periodicity in its onsets."""
    rng = np.random.default_rng(seed)
    n = int(seconds * SR)
    y = np.zeros(n)
    for line, (lo, hi, attack, base) in enumerate([(1.2, 2.8, 0.25, 110.0), (0.3, 0.9, 0.08, 440.0)]):
        at = 0
        while at < n:
            m = min(n - at, int(rng.uniform(lo, hi) * SR))
            env = np.minimum(1.0, np.arange(m) / (attack * SR)) * np.minimum(1.0, (m - np.arange(m)) / (0.1 * SR))
            steps = [0, 4, 7, 12] if line == 0 else [0]
            root = base * 2 ** (rng.choice([0, 2, 4, 5, 7, 9]) / 12)
            y[at:at + m] += env * sum(_tone(root * 2 ** (s / 12), m, rng) for s in steps) * (0.5 if line else 0.25)
            at += m
    return (0.3 * y / np.abs(y).max()).astype(np.float32)


def _speech_like(seconds, seed):
    """Glottal pulses at a pitch that wanders (random walk plus a rise or fall per syllable), syllables at
    about 4 per second shaped by a sine envelope, a pause after some words, formants moving per syllable."""
    from scipy.signal import lfilter

    rng = np.random.default_rng(seed)
    n = int(seconds * SR)
    t = np.arange(n) / SR
    edges = np.cumsum(rng.uniform(0.15, 0.35, size=int(seconds * 6) + 2))
    idx = np.searchsorted(edges, t)
    start = np.concatenate([[0.0], edges])[idx]
    frac = np.clip((t - start) / np.diff(np.concatenate([[0.0], edges, [edges[-1] + 1]]))[idx], 0, 1)
    walk = np.cumsum(rng.standard_normal(n // 512 + 2)) * 0.01
    f0 = rng.uniform(100, 220) * np.exp(np.interp(t, np.arange(walk.size) * 512 / SR, walk)
                                         + rng.uniform(-0.15, 0.15, edges.size + 1)[idx] * (frac - 0.5))
    pulses = np.diff(np.floor(np.cumsum(f0 / SR)), prepend=0.0)
    env = np.sin(np.pi * frac) ** 2 * (rng.uniform(size=edges.size + 1) > 0.25)[idx]
    voiced = lfilter([1.0], [1.0, -0.97], pulses) * env
    r = np.exp(-np.pi * 120.0 / SR)
    out = np.zeros(n)
    for a in range(0, n, 2048):
        f = 500.0 + 1500.0 * rng.uniform()
        out[a:a + 2048] = lfilter([1 - r], [1, -2 * r * np.cos(2 * np.pi * f / SR), r * r], voiced[a:a + 2048])
    return (0.2 * out / np.abs(out).max()).astype(np.float32)


@functools.lru_cache(maxsize=None)
def _non_music():
    rng = np.random.default_rng(3)
    out = {}
    for name, exponent, seconds in (("pink noise", 1.0, 60), ("brown noise", 2.0, 30), ("white noise", 0.0, 8)):
        spec = np.fft.rfft(rng.standard_normal(seconds * SR))
        spec[1:] /= np.arange(1, spec.size) ** (exponent / 2)
        x = np.fft.irfft(spec, seconds * SR)
        out[name] = (0.1 * x / x.std()).astype(np.float32)
    clicks = 1e-3 * rng.standard_normal(30 * SR)
    for a in rng.integers(0, clicks.size - 32, size=120):
        clicks[a:a + 32] += 0.5 * np.exp(-np.arange(32) / 4.0)
    out["clicks"] = clicks.astype(np.float32)
    t = np.arange(20 * SR) / SR
    out["a hum"] = (sum(0.1 / k * np.sin(2 * np.pi * 50 * k * t) for k in range(1, 6))
                    + 0.03 * rng.standard_normal(t.size)).astype(np.float32)
    for seed in range(3):
        out[f"speech {seed}"] = _speech_like(20.0, seed)
    return out


def test_held_pitches_tell_notes_from_noise_speech_and_a_hum():
    """Noise and clicks hold no pitch; speech-like sound holds little (its pitch glides, it pauses); a hum
    holds its few harmonics all the time; legato chords hold many notes most of the time."""
    found = {name: held_pitches(y, SR) for name, y in _non_music().items()}
    for name in ("pink noise", "brown noise", "white noise", "clicks"):
        assert found[name][0] < 0.05, (name, found[name])
    for name in ("speech 0", "speech 1", "speech 2"):
        assert found[name][0] < 0.3, (name, found[name])
    assert found["a hum"][0] > 0.8 and found["a hum"][1] <= 8, found["a hum"]
    share, notes = held_pitches(_legato(), SR)
    assert share > 0.8 and notes > 20, (share, notes)
    assert not any(sounds_tonal(*v) for v in found.values()) and sounds_tonal(share, notes)
    assert held_pitches(np.zeros(10 * SR, np.float32), SR) == (0.0, 0)


def test_non_music_is_refused_naming_both_signs():
    """Each is refused in one line that says its onsets are no more periodic than noise and it holds no
    notes, and names --bpm and --beats. (Speech seed 2's syllables happen to be periodic enough to pass the
    first test, steadiness 4.7: the old tracker danced it; the third sign, :mod:`gpchoreo.music.speech`,
    refuses it as speech.)"""
    for name, y in _non_music().items():
        if name == "speech 2":
            with pytest.raises(NoBeatError, match="speech 2: it sounds like speech.*--bpm.*--beats"):
                track_beats(y, SR, name=name)
            continue
        with pytest.raises(NoBeatError, match=f"no steady beat found in {name}: .*holds no notes.*--bpm.*--beats"):
            track_beats(y, SR, name=name)


def test_weak_tonal_music_is_danced_with_a_warning():
    """Rubato legato chords: onsets no more periodic than noise (the old tracker refused it), yet danced,
    with the tempo confidence 0 and a warning that names --bpm."""
    y = _legato()
    feat = compute_features(y, SR)
    assert estimate_tempo(feat.onset + feat.low, feat.fps)[1] < Z_REFUSE
    grid = track_beats(y, SR, name="legato.wav")
    conf = confidence_of(grid)
    assert len(grid.times) > 20 and conf.tempo == 0.0 and conf.doubtful
    line = doubt_warning(conf, "legato.wav")
    assert "(tempo 0.00); try --bpm BPM --offset SECONDS" in line.splitlines()[0]


@pytest.mark.skipif(not (DATA / "songs_more/ballroom_W_11.mp3").exists(), reason="needs ../shared/data")
def test_a_soft_waltz_excerpt_is_danced():
    """30 s of the waltz W_11 from 56.43 s (an excerpt of benchmarks/beats.py --excerpts): steadiness 1.9,
    refused by the old tracker; danced now, called doubtful."""
    y, sr = load_audio(DATA / "songs_more/ballroom_W_11.mp3", sr=SR)
    seg = y[int(round(56.4319 * sr)):int(round(56.4319 * sr)) + 30 * sr]
    feat = compute_features(seg, sr)
    assert estimate_tempo(feat.onset + feat.low, feat.fps)[1] < Z_REFUSE
    grid = track_beats(seg, sr, name="W_11")
    assert confidence_of(grid).doubtful and 40 < len(grid.times) < 60  # about 85 BPM over 30 s
