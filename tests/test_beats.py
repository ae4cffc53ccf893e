"""Beat tracking on real annotated clips (scored with mir_eval), bad input, CLI helpers, the command."""

from __future__ import annotations

import argparse
import sys
from functools import lru_cache

import numpy as np
import pytest

from gpchoreo.music.beatgrid import BeatGrid
from gpchoreo.music.grid_options import GridOptions, grid_for_song
from gpchoreo.music.tracking import track_beats
from gpchoreo.commands._grid import add_grid_arguments, grid_options
from gpchoreo.errors import NoBeatError, ParameterError
from gpchoreo.io.audio import load_audio
from gpchoreo.music.beatgrid import read_grid, write_grid

from conftest import DATA

CLIPS = {
    "waltz": ("beats/ballroom/Media-105901.wav", "beats/ballroom/Media-105901.beats", 3),
    "country": ("beats/gtzan/country.00000.wav", "beats/gtzan/gtzan_country_00000.beats", 4),
}


@lru_cache(maxsize=None)
def _audio(rel):
    return load_audio(DATA / rel)


@lru_cache(maxsize=None)
def _tracked(rel):
    y, sr = _audio(rel)
    return track_beats(y, sr)


@pytest.mark.parametrize("clip", sorted(CLIPS))
def test_f_measures_against_human_annotations(clip):
    mir_eval = pytest.importorskip("mir_eval")
    audio, beats, meter = CLIPS[clip]
    ref = read_grid(DATA / beats)
    est = _tracked(audio)
    f_beat = mir_eval.beat.f_measure(ref.times, est.times)  # ±70 ms window
    f_down = mir_eval.beat.f_measure(ref.downbeats, est.downbeats)
    assert f_beat >= 0.90, f_beat
    assert f_down >= 0.80, f_down
    assert est.meter == meter
    assert est.tempo == pytest.approx(ref.tempo, rel=0.03)


def test_short_clip_tempo():
    """madmom's 2.8 s sample (88 BPM, 4 beats): the tempo, not 4/3 of it; too short to tell the meter -> 4."""
    mir_eval = pytest.importorskip("mir_eval")
    ref = read_grid(DATA / "beats/madmom_tests/sample.beats")
    est = track_beats(*_audio("beats/madmom_tests/sample.wav"))
    assert mir_eval.beat.f_measure(ref.times, est.times) >= 0.9
    assert est.meter == 4


def test_fixed_meter_keeps_phase():
    est = track_beats(*_audio(CLIPS["waltz"][0]), meter=3)
    assert est.meter == 3
    np.testing.assert_allclose(est.downbeats, _tracked(CLIPS["waltz"][0]).downbeats)


def test_bad_audio_raises_no_beat():
    rng = np.random.default_rng(1)
    sr = 22050
    cases = {"silence": np.zeros(10 * sr, np.float32),
             "white noise": (0.1 * rng.standard_normal(20 * sr)).astype(np.float32),
             "short noise": (0.1 * rng.standard_normal(5 * sr)).astype(np.float32),
             "one second": _audio(CLIPS["country"][0])[0][:sr]}
    for name, y in cases.items():
        with pytest.raises(NoBeatError, match=f"no steady beat found in {name}"):
            track_beats(y, sr, name=name)


def test_non_finite_samples_are_a_parameter_error_not_no_beat():
    """An array with NaN or inf (the Python API; files are screened when decoded) names what is wrong."""
    from gpchoreo.errors import ParameterError

    y = _audio(CLIPS["country"][0])[0][: 10 * 22050].copy()
    for bad in (np.nan, np.inf):
        y[100] = bad
        with pytest.raises(ParameterError, match="clip: the samples contain NaN or infinite values"):
            track_beats(y, 22050, name="clip")


def test_hi_hats_between_beats_do_not_capture_the_tracker():
    """Kick on the beat, louder hi-hat clicks half-way between: beats must land on the kicks."""
    sr, bpm, dur = 22050, 120.0, 20.0
    rng = np.random.default_rng(0)
    y = np.zeros(int(dur * sr), np.float32)
    t = np.arange(int(0.15 * sr)) / sr
    kick = (np.sin(2 * np.pi * 60 * t) * np.exp(-t * 25)).astype(np.float32)
    hat = np.diff(rng.standard_normal(int(0.03 * sr) + 3), n=3)  # noise, high-passed like a real hi-hat
    hat = (hat / hat.std() * np.exp(-np.arange(hat.size) / 150)).astype(np.float32)
    kicks = np.arange(0.5, dur - 1, 60 / bpm)
    for k in kicks:
        i = int(k * sr)
        y[i:i + kick.size] += 0.6 * kick
        j = int((k + 30 / bpm) * sr)
        y[j:j + hat.size] += 0.9 * hat
    est = track_beats(y, sr)
    err = np.array([np.min(np.abs(kicks - b)) for b in est.times])
    assert np.median(err) < 0.05
    assert est.tempo == pytest.approx(bpm, rel=0.02)


def test_grid_runs_to_the_end_of_the_music_not_over_silence():
    """The last bars of a song still get beats (the tracker trims weak endings); trailing silence does not."""
    y, sr = _audio("songs/wavefile_short.mp3")  # 90 s; the music ends at ~89 s, weak onsets after ~81 s
    g = _tracked("songs/wavefile_short.mp3")
    assert 87.0 < g.times[-1] < 89.0
    assert np.ptp(np.diff(g.times[-20:])) < 0.02  # continued at the tracked tempo
    # kicks for 16 s, a held chord (no onsets) for 6 s, then 4 s of silence
    sr, bpm = 22050, 120.0
    t = np.arange(int(0.15 * sr)) / sr
    kick = (np.sin(2 * np.pi * 60 * t) * np.exp(-t * 25)).astype(np.float32)
    y = np.zeros(26 * sr, np.float32)
    kicks = np.arange(0.5, 16.0, 60 / bpm)
    for k in kicks:
        y[int(k * sr):int(k * sr) + kick.size] += 0.6 * kick
    tt = np.arange(int(16.2 * sr), 22 * sr) / sr
    y[int(16.2 * sr):22 * sr] += (0.3 * np.sin(2 * np.pi * 220 * tt) + 0.2 * np.sin(2 * np.pi * 330 * tt))
    g = track_beats(y, sr)
    assert 21.0 <= g.times[-1] <= 22.0, g.times[-5:]
    tail = g.times[g.times > 16.0]
    np.testing.assert_allclose(np.diff(tail), 0.5, atol=0.02)


def test_tempo_change_is_followed():
    """Two songs back to back (a DJ mix, a one-hour file): the grid follows each one's tempo."""
    sr = 22050
    t = np.arange(int(0.15 * sr)) / sr
    kick = (np.sin(2 * np.pi * 60 * t) * np.exp(-t * 25)).astype(np.float32)
    y = np.zeros(150 * sr, np.float32)
    kicks = np.concatenate([np.arange(0.5, 75, 60 / 128), np.arange(75.3, 149, 60 / 90)])
    for k in kicks:
        y[int(k * sr):int(k * sr) + kick.size] += 0.6 * kick
    g = track_beats(y, sr)
    for a, b, bpm in ((5, 65, 128), (85, 145, 90)):
        m = (g.times > a) & (g.times < b)
        assert 60 / np.median(np.diff(g.times[m])) == pytest.approx(bpm, rel=0.02)
    err = np.array([np.min(np.abs(kicks - b)) for b in g.times])
    assert np.mean(err < 0.05) > 0.9


def _beat_numbers_at(downbeats, ref: BeatGrid, tol: float) -> np.ndarray:
    """The reference's beat number at each of ``downbeats`` (those with a reference beat within ``tol`` s)."""
    j = np.abs(ref.times[None, :] - downbeats[:, None]).argmin(axis=1)
    near = np.abs(ref.times[j] - downbeats) < tol
    return ref.beat_numbers[j[near]]


def test_wavefile_bar_lines_match_the_real_dance():
    """WAVEFILE's dancer lands beat 1 where the song's bar starts (the motion's downbeats agree with madmom's in
    every bar); our downbeats must fall on the motion's beat 1 (motion time = audio time + 155/30 s, corpus.toml).

    Four-on-the-floor: every beat carries the same kick, so only the bass-note change tells the bar line
    (without it the bar line came one beat late)."""
    from gpchoreo.body.motion import load_motion
    from gpchoreo.music.motion_beats import grid_from_motion

    g = _tracked("songs/wavefile_short.mp3")
    motion_grid = grid_from_motion(load_motion(DATA / "dances/wavefile/wavefile_v2.vmd"))
    in_audio = BeatGrid(motion_grid.times - 155 / 30, motion_grid.beat_numbers)
    nums = _beat_numbers_at(g.downbeats, in_audio, tol=0.5 * g.period)
    assert nums.size >= 40
    assert np.mean(nums == 1) >= 0.9, np.bincount(nums)
    # and within a few frames: the bar phase is right, not merely the beat
    lines = in_audio.downbeats
    err = np.array([np.min(np.abs(lines - d)) for d in g.downbeats if lines[0] - 0.1 < d < lines[-1] + 0.1])
    # 4 frames: the motion's own grid runs 2.5 frames (median) after the song's beats and drifts by
    # +-4 frames (its tempo reads 0.3 % fast; benchmarks/motion_beats.py, issue 10). At the wrong
    # offset 160 the two errors cancelled and 3 frames passed.
    assert np.median(err) < 4 / 30, np.median(err)


def _madmom_available():
    import importlib.util

    return importlib.util.find_spec("madmom") is not None


@pytest.mark.skipif(not _madmom_available(), reason="madmom (pip install gpchoreo[madmom]) not installed")
def test_madmom_tracker_on_the_waltz():
    mir_eval = pytest.importorskip("mir_eval")
    audio, beats, meter = CLIPS["waltz"]
    ref = read_grid(DATA / beats)
    g = grid_for_song(DATA / audio, _args(["--tracker", "madmom"]), *_audio(audio))
    assert g.meter == meter
    assert mir_eval.beat.f_measure(ref.times, g.times) >= 0.9
    assert mir_eval.beat.f_measure(ref.downbeats, g.downbeats) >= 0.8
    g4 = grid_for_song(DATA / audio, _args(["--tracker", "madmom", "--meter", "4"]), *_audio(audio))
    assert g4.meter == 4  # a fixed meter is passed on to the bar-pointer model


@pytest.mark.skipif(not _madmom_available(), reason="madmom (pip install gpchoreo[madmom]) not installed")
def test_wavefile_downbeats_on_madmoms_beat_one():
    from gpchoreo.music.madmom_tracker import track_beats_madmom

    ref = track_beats_madmom(*_audio("songs/wavefile_short.mp3"))
    g = _tracked("songs/wavefile_short.mp3")
    nums = _beat_numbers_at(g.downbeats, ref, tol=0.1)
    assert nums.size >= 40
    assert np.mean(nums == 1) >= 0.9, np.bincount(nums)


def test_madmom_missing_is_one_line(monkeypatch):
    for mod in [m for m in sys.modules if m.startswith("madmom.")]:
        monkeypatch.delitem(sys.modules, mod)
    monkeypatch.setitem(sys.modules, "madmom", None)  # makes every `import madmom...` fail
    y, sr = _audio(CLIPS["country"][0])
    with pytest.raises(ParameterError, match=r"pip install gpchoreo\[madmom\]"):
        grid_for_song("x.wav", _args(["--tracker", "madmom"]), samples=y, sr=sr)


def _args(argv):
    p = argparse.ArgumentParser()
    add_grid_arguments(p)
    return grid_options(p.parse_args(argv))


def test_grid_for_song_sources(tmp_path):
    song = DATA / CLIPS["country"][0]
    y, sr = _audio(CLIPS["country"][0])
    g = grid_for_song(song, _args(["--bpm", "120", "--offset", "0.5", "--meter", "3"]))
    assert g.meter == 3 and g.tempo == pytest.approx(120) and g.downbeats[0] == pytest.approx(0.5)
    assert g.times[-1] <= y.shape[0] / sr
    ref = read_grid(DATA / CLIPS["country"][1])
    g2 = grid_for_song(song, _args(["--beats", str(DATA / CLIPS["country"][1]), "--downbeat-shift", "1"]))
    np.testing.assert_allclose(g2.downbeats[:2], ref.times[[1, 5]])
    g4 = grid_for_song(song, _args(["--beats", str(DATA / CLIPS["country"][1]), "--downbeat-shift", "1",
                                    "--downbeat-shift=-1@10", "--downbeat-shift", "2@20.5"]))
    assert g4 == ref.shift_downbeat(1).shift_downbeat(-1, 10.0).shift_downbeat(2, 20.5)
    assert g4 == grid_for_song(song, GridOptions(beats=DATA / CLIPS["country"][1], downbeat_shift=1,
                                                 bar_line_shifts=[(-1, 10), (2, 20.5)]))
    g3 = grid_for_song(song, _args(["--downbeat-shift", "-1"]), samples=y, sr=sr)
    assert g3 == _tracked(CLIPS["country"][0]).shift_downbeat(-1)
    with pytest.raises(ParameterError, match="--offset needs --bpm"):
        GridOptions(offset=0.2)
    with pytest.raises(ParameterError, match="either --beats or --bpm"):
        _args(["--bpm", "100", "--beats", "x.beats"])
    for bad in (dict(bpm=1e9), dict(bpm=120, offset=1e308), dict(meter=1), dict(downbeat_shift=10 ** 20),
                dict(tracker="x"), dict(bar_line_shifts=((1.5, 3.0),)), dict(bar_line_shifts=((1, float("nan")),)),
                dict(bar_line_shifts=(1,)), dict(bar_line_shifts=((True, 3.0),)), dict(bar_line_shifts=((1, -2.0),))):
        with pytest.raises(ParameterError):
            GridOptions(**bad)


def test_beats_command(tmp_path, capsys):
    from gpchoreo.cli import main

    out, png = tmp_path / "g.beats", tmp_path / "g.png"
    song = DATA / CLIPS["waltz"][0]
    assert main(["-q", "beats", str(song), "-o", str(out), "--plot", str(png)]) == 0
    stdout = capsys.readouterr().out
    assert "meter 3" in stdout and "BPM" in stdout
    g = read_grid(out)
    assert g.meter == 3 and png.stat().st_size > 10_000
    # a bad file: one line, exit 2, no output written
    bad = tmp_path / "bad.mp3"
    bad.write_bytes(b"\x00" * 1000)
    assert main(["beats", str(bad), "-o", str(tmp_path / "o.beats")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "bad.mp3" in err
    assert not (tmp_path / "o.beats").exists()


def test_write_refuses_to_overwrite_input(tmp_path):
    p = tmp_path / "a.beats"
    g = BeatGrid.from_bpm(100, 0, 4, 5)
    write_grid(g, p)
    with pytest.raises(ParameterError):
        write_grid(g, p, inputs=[p])


@pytest.mark.parametrize("half", [1, 2, 4])
def test_the_beat_times_line_fit_is_scipys_savitzky_golay_bit_for_bit(half):
    """tracking._smooth_times does what scipy.signal.savgol_filter(order 1, mode "interp") does, without
    importing scipy.signal (1.27 s): checked on beat sequences with drifting tempo and jitter, any length."""
    from scipy.signal import savgol_filter

    from gpchoreo.music.tracking import _smooth_times

    rng = np.random.default_rng(half)
    for _ in range(60):
        n = int(rng.integers(2 * half + 1, 900))
        t = np.cumsum(0.3 + 0.4 * rng.random() + 0.01 * rng.standard_normal(n)) + 10 * rng.random()
        np.testing.assert_array_equal(_smooth_times(t, half), savgol_filter(t, 2 * half + 1, 1, mode="interp"))


def test_tracking_a_song_does_not_import_scipy_signal():
    """scipy.signal (with scipy.stats and scipy.optimize under it) took 1.27 s of a 2-s `gpchoreo beats`."""
    import subprocess

    code = ("import sys, numpy as np; from gpchoreo.music.tracking import track_beats; "
            "t = np.arange(0, 20, 1 / 22050); y = (np.sin(2 * np.pi * 60 * t) * (t % 0.5 < 0.05)).astype('float32'); "
            "track_beats(y, 22050); print('scipy.signal' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"
