"""The third sign (speech, :mod:`gpchoreo.music.speech`): speech whose syllables are periodic enough for the
onset test is refused in one line naming the file and --bpm / --beats, while music with vocals and a drum
loop with gaps between its hits are still danced. No espeak-ng here (CI has none): the speech is synthetic."""

from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from gpchoreo.cli import main
from gpchoreo.errors import NoBeatError
from gpchoreo.io.audio import load_audio
from gpchoreo.music.confidence import Z_REFUSE
from gpchoreo.music.speech import (SPEECH_BASS_DB, SPEECH_GAPS, SPEECH_HELD, bass_level, gap_share,
                                   speech_signs)
from gpchoreo.music.features import compute_features
from gpchoreo.music.tempo import estimate_tempo
from gpchoreo.music.tracking import track_beats

SR = 22050
DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def _speech(seconds, seed, syllable=None):
    """Glottal pulses at a wandering pitch through two formants that move per syllable; syllables shaped
    by a sine envelope, words of 2-4 syllables, a pause after some words. ``syllable`` (s): every syllable
    that long and every word four syllables (a chant, as periodic as a drum); else 0.15-0.35 s each."""
    from scipy.signal import lfilter

    rng = np.random.default_rng(seed)
    n = int(seconds * SR)
    t = np.arange(n) / SR
    k = int(seconds * 8) + 2
    lengths = np.full(k, syllable) if syllable else rng.uniform(0.15, 0.35, size=k)
    edges = np.cumsum(lengths)
    idx = np.searchsorted(edges, t)
    start = np.concatenate([[0.0], edges])[idx]
    frac = np.clip((t - start) / np.concatenate([lengths, [1.0]])[idx], 0, 1)
    walk = np.cumsum(rng.standard_normal(n // 512 + 2)) * 0.01
    f0 = rng.uniform(110, 220) * np.exp(np.interp(t, np.arange(walk.size) * 512 / SR, walk)
                                         + rng.uniform(-0.15, 0.15, k + 1)[idx] * (frac - 0.5))
    pulses = np.diff(np.floor(np.cumsum(f0 / SR)), prepend=0.0)
    word = np.arange(k + 1) // 4 if syllable else np.cumsum(rng.integers(2, 5, size=k + 1))
    pause = rng.uniform(size=word.max() + 1) < 0.3
    env = np.sin(np.pi * frac) ** 2 * ~pause[word[idx]]
    # a voice: the glottal source's -12 dB/octave and the lips' +6 dB/octave, through moving formants
    voiced = lfilter([1.0, -1.0], [1.0, -1.9, 0.9025], pulses) * env
    out = np.zeros(n)
    for lo, hi in ((300.0, 900.0), (900.0, 2300.0)):
        fc = rng.uniform(lo, hi, size=k + 1)
        r = np.exp(-np.pi * 120.0 / SR)
        for a in range(0, n, 1024):
            c = 2 * r * np.cos(2 * np.pi * fc[idx[a]] / SR)
            out[a:a + 1024] += lfilter([1 - r], [1, -c, r * r], voiced[a:a + 1024])
    return (0.2 * out / np.abs(out).max()).astype(np.float32)


def _drum_loop(seconds=20.0, bpm=172.0, seed=0):
    """Kick, snare and a bass note on each beat, each dying away within the beat: gaps between the hits
    (like the drum-and-bass stem in ../shared), no held pitches, a strong bass."""
    rng = np.random.default_rng(seed)
    n = int(seconds * SR)
    y = np.zeros(n)
    beat = 60.0 / bpm
    m = int(0.6 * beat * SR)
    tt = np.arange(m) / SR
    kick = np.sin(2 * np.pi * (50 * tt + 60 * (1 - np.exp(-tt / 0.03)) * 0.03)) * np.exp(-tt / 0.08)
    snare = rng.standard_normal(m) * np.exp(-tt / 0.04)
    for i, at in enumerate(np.arange(0, seconds - 1, beat)):
        a = int(at * SR)
        note = 41.2 * 2 ** (rng.choice([0, 3, 5, 7]) / 12)
        y[a:a + m] += kick + (0.5 * snare if i % 2 else 0) + 0.6 * np.sin(2 * np.pi * note * tt) * np.exp(-tt / 0.1)
    return (0.3 * y / np.abs(y).max()).astype(np.float32)


def _steadiness(y):
    feat = compute_features(y, SR)
    return estimate_tempo(feat.onset + feat.low, feat.fps)[1]


#: (seconds, seed, syllable length). Not every chant is caught: with seed 1 and 0.27-s syllables the voice
#: holds its pitch in 0.40 of the frames (speech < 0.35) and is danced; benchmarks/refusal.py counts such misses.
CHANTS = {f"chant {seed}.wav": (30.0, seed, 0.25 + 0.02 * seed) for seed in (0, 2)}


@pytest.mark.parametrize("name", list(CHANTS))
def test_periodic_speech_is_refused_as_speech(name):
    """Chanted speech (one syllable every 0.25-0.29 s) passes the onset test by far, so the old tracker danced
    it; now it is refused with one line that names the file, says it sounds like speech, and names --bpm and
    --beats."""
    y = _speech(*CHANTS[name][:2], syllable=CHANTS[name][2])
    assert _steadiness(y) > 2 * Z_REFUSE
    with pytest.raises(NoBeatError) as exc:
        track_beats(y, SR, name=name)
    line = str(exc.value)
    assert "\n" not in line and line.startswith(f"no steady beat found in {name}: it sounds like speech")
    assert "--bpm" in line and "--beats" in line


def test_speech_with_irregular_syllables_that_passes_the_onset_test_is_refused():
    """Of ten 20-s talkers (random syllable lengths) the ones whose syllables happen to look periodic pass
    the onset test (the old tracker danced them); every one is refused now, by one sign or the other."""
    passed = 0
    for seed in range(10):
        y = _speech(20.0, seed)
        passed += _steadiness(y) >= Z_REFUSE
        with pytest.raises(NoBeatError, match="--bpm.*--beats"):
            track_beats(y, SR, name=f"talk {seed}.wav")
    assert passed >= 1  # the third sign had something to do


def test_a_drum_loop_with_gaps_is_danced():
    """A drum loop is as gappy as speech and holds no notes, but its bass is strong: danced."""
    y = _drum_loop()
    signs = speech_signs(y, SR, compute_features(y, SR).level, SR / 512)
    assert signs.gaps >= SPEECH_GAPS and signs.bass_db >= SPEECH_BASS_DB and not signs.is_speech
    grid = track_beats(y, SR, name="loop.wav")
    assert abs(60.0 / np.median(np.diff(grid.times)) / 172.0 - 1) < 0.03 or \
        abs(60.0 / np.median(np.diff(grid.times)) / 86.0 - 1) < 0.03


def test_a_metronome_is_danced():
    """A click track (30-ms beeps of 880 Hz, 120 BPM) is all gaps, holds no pitch and has no bass, but it is
    mostly silence, which speech is not: danced at 120 BPM (the speech sign's first version refused it)."""
    t = np.arange(20 * SR) / SR
    y = (0.5 * np.sin(2 * np.pi * 880 * t) * (np.mod(t, 0.5) < 0.03)).astype(np.float32)
    grid = track_beats(y, SR, name="metronome.wav")
    assert abs(60.0 / np.median(np.diff(grid.times)) - 120.0) < 1.0


def test_speech_signs_measure_what_they_say():
    """gap_share: known gaps in a level track (a lead-in silence is no gap); bass_level: two sines of known
    power; speech_signs skips the costly measures when there are no gaps."""
    fps = 100.0
    level = np.full(1000, 60.0)
    level[:50] = -100.0                    # lead-in: not a gap
    for a in range(100, 900, 100):
        level[a:a + 20] = 30.0             # 8 gaps of 0.2 s, 30 dB down
    level[950:955] = 30.0                  # 0.05 s: too short
    level[960:970] = 45.0                  # only 15 dB down: not quiet
    assert gap_share(level, fps) == pytest.approx(160 / 1000)
    t = np.arange(5 * SR) / SR
    y = (0.1 * np.sin(2 * np.pi * 60 * t) + 0.3 * np.sin(2 * np.pi * 1000 * t)).astype(np.float32)
    assert bass_level(y, SR) == pytest.approx(10 * np.log10(0.01 / (0.01 + 0.09)), abs=0.3)
    steady = np.sin(2 * np.pi * 220 * t).astype(np.float32)
    signs = speech_signs(steady, SR, compute_features(steady, SR).level, SR / 512)
    assert signs.gaps == 0.0 and np.isnan(signs.held) and np.isnan(signs.bass_db) and not signs.is_speech
    assert 0 < SPEECH_HELD < 0.5  # below the held share that makes audio tonal music


def test_cli_refuses_speech_in_one_line(tmp_path, capsys):
    """`gpchoreo beats` on chanted speech: exit 2, one line naming the file and --bpm / --beats, no output."""
    wav = tmp_path / "chant.wav"
    sf.write(wav, _speech(30.0, 0, syllable=0.25), SR)
    out = tmp_path / "grid.txt"
    rc = main(["-q", "beats", str(wav), "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert "chant.wav" in err[0] and "speech" in err[0] and "--bpm" in err[0] and "--beats" in err[0]
    assert not out.exists()


SONGS = [("songs/wavefile_short.mp3", 42.4), ("songs_more/choice_drum_bass.ogg", 0.9),
         ("songs_more/vibe_ace.ogg", 8.4)]


@pytest.mark.skipif(not (DATA / "songs_more").is_dir(), reason="needs ../shared/data")
@pytest.mark.parametrize("rel,start", SONGS)
def test_real_song_excerpts_are_danced(rel, start):
    """Real excerpts (benchmarks/beats.py --excerpts cuts): the Vocaloid pop song (vocals), the drum-and-bass
    stem (gaps between hits, few held notes: the bass keeps it music) and the jazz song are danced."""
    y, sr = load_audio(DATA / rel, sr=SR)
    seg = y[int(start * sr):int((start + 15.0) * sr)]
    assert len(track_beats(seg, sr, name=rel).times) > 15
