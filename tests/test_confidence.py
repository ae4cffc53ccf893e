"""Tempo, meter and confidence of the default tracker: one tempo for a steady song, meter statistics
checked against scipy, refusal of non-music only, the confidence on the grid, and the warnings."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from gpchoreo.errors import NoBeatError
from gpchoreo.io.audio import load_audio
from gpchoreo.music.beatgrid import BeatGrid
from gpchoreo.music.confidence import GridConfidence, doubt_explanation, doubt_warning, unsure_beats, unsure_spans
from gpchoreo.music.meter import bar_novelty, f_statistic
from gpchoreo.music.tracking import attach_confidence, confidence_of, track_beats

from conftest import DATA

SR = 22050


def _hit(y, t, sound, gain=1.0):
    i = int(t * SR)
    n = min(sound.size, y.size - i)
    if n > 0:
        y[i:i + n] += gain * sound[:n]


def _drums(seconds, bpm, dotted=None, seed=0):
    """Kick on 1 and 3, snare on 2 and 4, closed hi-hat eighths; ``dotted``: (start, end) s where the
    drums drop out and only a kick every dotted quarter (1.5 beats, as in a breakdown) plays."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(0.15 * SR)) / SR
    kick = (np.sin(2 * np.pi * 60 * t) * np.exp(-t * 25)).astype(np.float32)
    snare = (rng.standard_normal(t.size) * np.exp(-t * 30)).astype(np.float32) * 0.5
    hat = np.diff(rng.standard_normal(int(0.03 * SR) + 3), n=3)
    hat = (hat / hat.std() * np.exp(-np.arange(hat.size) / 150)).astype(np.float32) * 0.3
    y = np.zeros(int(seconds * SR), np.float32)
    p = 60.0 / bpm
    beats = np.arange(0.5, seconds - 1, p)
    for k, b in enumerate(beats):
        if dotted is not None and dotted[0] <= b < dotted[1]:
            if k % 3 == 0:
                _hit(y, b, kick, 0.8)
            elif k % 3 == 1:
                _hit(y, b + p / 2, kick, 0.8)
            continue
        _hit(y, b, kick if k % 2 == 0 else snare, 0.6)
        _hit(y, b, hat, 0.5)
        _hit(y, b + p / 2, hat, 0.5)
    return y, beats


def test_steady_song_keeps_one_tempo():
    """A 105-BPM song with a 60-s passage of dotted quarters (70 BPM there) gets one tempo throughout:
    no tempo window at a metrical relative (2/3) of the song's tempo."""
    y, beats = _drums(180.0, 105.0, dotted=(60.0, 120.0))
    g = track_beats(y, SR)
    period = np.diff(g.times)
    assert np.all(np.abs(60.0 / period / 105.0 - 1) < 0.03), (60 / period.min(), 60 / period.max())
    err = np.array([np.min(np.abs(beats - b)) for b in g.times if beats[0] <= b <= beats[-1]])
    assert np.mean(err < 0.05) > 0.9


def test_f_statistic_matches_scipy():
    from scipy.stats import f_oneway

    rng = np.random.default_rng(3)
    x = rng.standard_normal(103) + np.tile([1.0, 0.0, 0.2], 35)[:103]
    for m in (3, 4):
        ref = f_oneway(*[x[p::m] for p in range(m)]).statistic
        assert f_statistic(x, m) == pytest.approx(ref, rel=1e-10)


def test_a_constant_cue_is_no_evidence_for_either_meter():
    """A cue without variance (a click track's silent chroma) gives F = 1 for both meters, so the meter
    margin stays finite (it was log 0 - log 0 = NaN, and the meter confidence NaN with it; the click track
    of ``test_grid_hints.py`` checks that end to end)."""
    assert f_statistic(np.zeros(40), 3) == 1.0 == f_statistic(np.full(40, 2.5), 4)
    assert f_statistic(np.tile([1.0, 0.0, 0.0, 0.0], 10), 4) > 100   # the grouping still tells


def test_bar_novelty_peaks_where_the_progression_restarts():
    """Chords change every two beats, but the two-bar window only repeats from beat 1 of each 8-beat phrase."""
    chords = np.eye(12)[[0, 0, 5, 5, 7, 7, 0, 0, 9, 9, 5, 5, 7, 7, 7, 7]]  # 4 bars of 4/4, one phrase
    cn = np.tile(chords, (6, 1)) + 0.01
    nov = bar_novelty(cn, 4)
    inner = np.arange(16, cn.shape[0] - 16)
    means = [nov[inner[inner % 4 == p]].mean() for p in range(4)]
    assert means[0] > means[2] and np.argmax(means) == 0


@lru_cache(maxsize=None)
def _clip(rel):
    return track_beats(*load_audio(DATA / rel))


@pytest.mark.parametrize("rel", ["beats/ballroom/Media-105901.wav", "beats/gtzan/country.00000.wav"])
def test_clear_clips_are_sure(rel):
    g = _clip(rel)
    conf = confidence_of(g)
    assert isinstance(conf, GridConfidence)
    assert conf.unsure.shape == g.times.shape
    assert not conf.doubtful and conf.overall > 0.7, conf.describe()
    assert doubt_warning(conf, rel) is None


def test_refusals_name_the_way_out():
    rng = np.random.default_rng(5)
    pink = np.fft.irfft(np.fft.rfft(rng.standard_normal(20 * SR)) / np.sqrt(np.arange(10 * SR + 1) + 1.0))
    for name, y in {"pink noise": (0.1 * pink / pink.std()).astype(np.float32),
                    "silence": np.zeros(5 * SR, np.float32)}.items():
        with pytest.raises(NoBeatError, match=f"no steady beat found in {name}.*--bpm.*--beats"):
            track_beats(y, SR, name=name)


def test_unsure_beats_where_the_beat_drops_out():
    """Kicks for 20 s, then a steady hiss with no beat for 20 s: the grid continued over the hiss is unsure."""
    fps = SR / 512
    env = np.zeros(int(40 * fps))
    times = np.arange(0.5, 39.5, 0.5)
    for t in times[times < 20]:
        env[int(t * fps)] = 5.0
    env[int(20 * fps):] += np.random.default_rng(0).random(env.size - int(20 * fps))
    u = unsure_beats(env, fps, times)
    assert not u[times < 17].any()
    assert u[times > 23].all()
    spans = unsure_spans(times, u)
    assert len(spans) == 1 and 17 < spans[0][0] < 23 and spans[0][1] >= times[-1]


def _doubtful_grid():
    g = BeatGrid.from_bpm(120, 0.0, 4, 20.0)
    return attach_confidence(g, GridConfidence(tempo=0.9, meter=0.9, phase=0.1, unsure=np.zeros(len(g), bool)))


def test_a_bar_phase_below_even_odds_is_doubtful_alone():
    """Tempo and meter sure, overall well above DOUBTFUL_BELOW: a bar phase of 0.4 (above WEAK_PART) still
    makes the grid doubtful, and the warning names --downbeat-shift first; 0.6 does not."""
    from gpchoreo.music.confidence import DOUBTFUL_BELOW, PHASE_WEAK, WEAK_PART

    unsure = np.zeros(4, bool)
    shaky = GridConfidence(tempo=0.95, meter=0.95, phase=0.4, unsure=unsure)
    assert WEAK_PART < shaky.phase < PHASE_WEAK and shaky.overall > DOUBTFUL_BELOW + 0.1
    assert shaky.doubtful and shaky.weakest() == "bar phase"
    assert "try --downbeat-shift" in doubt_warning(shaky, "song.mp3")
    assert not GridConfidence(tempo=0.95, meter=0.95, phase=0.6, unsure=unsure).doubtful
    # the tempo and the meter keep the lower bar
    assert not GridConfidence(tempo=0.3, meter=0.95, phase=0.95, unsure=unsure).doubtful
    assert GridConfidence(tempo=0.2, meter=0.95, phase=0.95, unsure=unsure).doubtful


def test_doubt_warning_names_the_fixes():
    conf = confidence_of(_doubtful_grid())
    w = doubt_warning(conf, "song.mp3")
    first, second = w.splitlines()
    assert first.startswith("song.mp3: doubtful beat grid (bar phase") and "try --downbeat-shift" in first
    for opt in ("--bpm", "--meter", "--offbeat", "--explain"):
        assert opt in second
    explained = "\n".join(doubt_explanation(conf, "song.mp3"))
    for opt in ("--bpm BPM --offset SECONDS", "--meter 3|4", "--downbeat-shift", "--beats FILE", "--offbeat"):
        assert opt in explained
    assert doubt_warning(None, "x") is None  # a --bpm or --beats grid has no tracker doubt


def test_dance_warns_on_a_doubtful_grid(capsys):
    from gpchoreo.commands.dance import warn_if_doubtful

    assert warn_if_doubtful(_doubtful_grid(), "song.mp3")
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 2 and "try --downbeat-shift" in lines[0] and all(len(x) <= 120 for x in lines)
    assert not warn_if_doubtful(_clip("beats/gtzan/country.00000.wav"), "country.wav")
    assert capsys.readouterr().err == ""


def test_downbeat_shift_settles_the_phase_doubt():
    from gpchoreo.music.grid_options import GridOptions, grid_for_song

    rel = "beats/gtzan/country.00000.wav"
    y, sr = load_audio(DATA / rel)
    g = grid_for_song(DATA / rel, GridOptions(downbeat_shift=1), samples=y, sr=sr)
    assert confidence_of(g).phase == 1.0
    assert confidence_of(grid_for_song(DATA / rel, GridOptions(bpm=90), samples=y, sr=sr)) is None


def test_beats_command_prints_confidence_and_warns(tmp_path, capsys):
    """The Brahms (tempo changes from ~150 to ~115 BPM) is tracked, not refused, and called doubtful."""
    from gpchoreo.cli import main

    song = DATA / "songs_more/brahms_hungarian_dance_5.ogg"
    png = tmp_path / "b.png"
    assert main(["-q", "beats", str(song), "--plot", str(png)]) == 0
    out, err = capsys.readouterr()
    assert "confidence" in out and "meter" in out and "BPM" in out
    assert "doubtful" in err and "--bpm" in err and "--beats" in err
    assert png.stat().st_size > 10_000


def _soft_song(meter, bpm, bars, seed=0):
    """Soft-attack tones (40 ms rise, no drums): a bass note on beat 1 of each bar, the chord on the other
    beats, a new chord every bar. Returns audio and the downbeat times."""
    rng = np.random.default_rng(seed)
    p = 60.0 / bpm
    y = np.zeros(int((bars * meter * p + 2) * SR), np.float32)
    n = int(0.9 * p * SR)
    t = np.arange(n) / SR
    env = np.minimum(1.0, t / 0.04) * np.exp(-t * 3.0)
    roots = rng.choice([0, 5, 7, 9, 2, 4], size=bars)
    downbeats = []
    for b in range(bars):
        f0 = 55.0 * 2 ** (roots[b] / 12)
        for k in range(meter):
            at = 0.5 + (b * meter + k) * p
            if k == 0:
                tone = np.sin(2 * np.pi * f0 * t) + 0.5 * np.sin(2 * np.pi * 2 * f0 * t)
                downbeats.append(at)
            else:
                tone = sum(np.sin(2 * np.pi * f0 * 4 * 2 ** (iv / 12) * t) for iv in (0, 4, 7)) * 0.35
            _hit(y, at, (0.3 * env * tone).astype(np.float32))
    return y, np.array(downbeats)


@pytest.mark.parametrize("meter,bpm", [(3, 86.0), (4, 96.0)])
def test_soft_music_without_drums_is_danced_in_its_meter(meter, bpm):
    """A drumless waltz (3/4) and a slow 4/4 ballad: tracked (not refused), in their meter, bar lines on the
    bass notes (within a quarter beat: on these tones, which start from silence, the log-spectral flux peaks
    as the window reaches the onset, so beats come about 70 ms early)."""
    y, downbeats = _soft_song(meter, bpm, bars=24)
    g = track_beats(y, SR, name="soft")
    assert g.meter == meter
    assert g.tempo == pytest.approx(bpm, rel=0.03)
    hit = [np.min(np.abs(g.downbeats - d)) < 0.25 * 60.0 / bpm for d in downbeats[2:-2]]
    assert np.mean(hit) > 0.9


@pytest.mark.parametrize("song", ["song.mp3", "/music/" + "長い曲名" * 40 + ".mp3", "x" * 400 + ".wav"])
@pytest.mark.parametrize("kw", [dict(phase=0.3, downbeat_shifts=(-1, 2, 1)), dict(level=0.1, other_bpm=176.4),
                                dict(meter=0.1), dict(tempo=0.1), dict(phase=0.2)])
def test_every_warning_line_fits_120_characters_and_the_first_names_one_fix(song, kw):
    base = {"tempo": 0.95, "meter": 0.95, "phase": 0.95, "unsure": np.zeros(4, bool), **kw}
    conf = GridConfidence(**base)
    lines = ("gpchoreo: warning: " + doubt_warning(conf, song)).splitlines()
    assert len(lines) == 2 and all(len(x) <= 120 for x in lines), lines
    assert lines[0].count(" try ") == 1 and " else " not in lines[0].split(" try ")[1].split(" (")[0]
    first_fix = doubt_explanation(conf, song)[3].removeprefix("  try first: ").split(" (")[0]
    assert first_fix in lines[0]


def test_beats_explain_prints_every_fix(capsys):
    from gpchoreo.cli import main

    song = DATA / "songs_more" / "ballroom_R_1.mp3"
    assert main(["-q", "beats", str(song), "--explain"]) == 0
    stdout, stderr = capsys.readouterr()
    out = stdout.splitlines()
    assert out[1].startswith("ballroom_R_1.mp3: confidence ") and "try first:" in stdout
    assert sum(x.startswith("  else:") for x in out) == 5 and stderr == ""
