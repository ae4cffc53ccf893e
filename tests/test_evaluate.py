"""evaluate_motion and `gpchoreo evaluate` on real dances and on synthetic motions with known beats."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gpchoreo.music.beatgrid import BeatGrid
from gpchoreo.cli import main
from gpchoreo.errors import NoBeatError, ParameterError
from gpchoreo.measure.evaluate import METRICS, evaluate_motion, world_positions
from gpchoreo.body.motion import Motion, load_motion

START = 155  # WAVEFILE's audio_start_frame (corpus.toml)
CROP = 20.0  # seconds of the song evaluated, to stay fast


@pytest.fixture(scope="session")
def wavefile(data_dir):
    """The real WAVEFILE dance cropped to the first 20 s of its song, and the song's tracked grid."""
    from gpchoreo.music.tracking import track_beats
    from gpchoreo.io.audio import load_audio

    samples, sr = load_audio(data_dir / "songs" / "wavefile_short.mp3")
    # track the whole song (a short excerpt misleads the meter/tempo inference), then crop
    grid = track_beats(samples, sr).crop(0.0, CROP)
    motion = load_motion(data_dir / "dances" / "wavefile" / "wavefile_v2.vmd")
    motion = motion.frames(0, START + int(CROP * 30) + 1)
    pos, _, _ = world_positions(motion)
    return motion, grid, pos


def swing_motion(period: float, first_beat: float, audio_start_frame: int, seconds: float) -> Motion:
    """センター swinging as cos(pi (t - first_beat) / period) in audio time: speed zero on every beat."""
    n = audio_start_frame + int(seconds * 30) + 1
    t_audio = (np.arange(n) - audio_start_frame) / 30.0
    m = Motion.rest(["センター", "上半身", "下半身"], n)
    m.positions[:, 0, 0] = 2.0 * np.cos(np.pi * (t_audio - first_beat) / period)
    return m


# ----------------------------------------------------------------------------- real dance

def test_real_dance_metrics_are_finite_and_sane(wavefile):
    motion, grid, pos = wavefile
    r = evaluate_motion(motion, grid, START, duration=CROP, positions=pos, clusters=[0, 1, 1])
    for k, v in r.items():
        assert np.isfinite(v), k
    assert set(r) == set(METRICS) - {"fid_k"}
    assert 0.0 <= r["beat_align"] <= 1.0 and 0.0 <= r["beat_align_fact"] <= 1.0
    assert 2.0 < r["energy"] < 30.0                      # a real dance: units/s of a ~20-unit-tall body
    assert 0.0 <= r["foot_below_floor"] < 0.2            # a real dance mostly stands on the floor
    assert r["foot_planted"] > 0.3
    # a real dance is as smooth at the song's bar lines as inside bars
    assert 0.5 < r["accel_ratio_p99"] < 1.5
    assert r["n_bars"] >= 8 and r["n_music_beats"] >= 35
    assert r["seconds"] == pytest.approx(CROP, abs=0.1)
    assert r["distinct_clusters"] == 2


def test_real_dance_beat_align_depends_on_phase(wavefile):
    # The dance is rhythmic at the song's beat: shifting it by half a beat from its best alignment
    # must lose clearly.
    motion, grid, pos = wavefile
    half = int(round(grid.period * 30 / 2))
    score = {s: evaluate_motion(motion, grid, START + s, duration=CROP - 1, positions=pos)["beat_align"]
             for s in range(-half, half + 1)}
    best = max(score, key=score.get)
    opposite = best - half if best >= 0 else best + half
    assert score[best] > 1.5 * score[opposite]
    assert score[best] > 0.2


def test_real_dance_is_on_the_beat_at_155_and_early_at_160(wavefile, data_dir):
    """The lag metric on the one dance whose song offset is known: WAVEFILE hits its song's beats at
    frame 155 (corpus.toml); evaluated as if the song started at 160 the same dance is 5 frames early.
    The whole song: its first 20 s alone are 5 frames early (the dancer's pauses wander by a few
    frames around the beat from section to section; benchmarks/motion_beats.py)."""
    from gpchoreo.music.beatgrid import read_grid
    motion = load_motion(data_dir / "dances" / "wavefile" / "wavefile_v2.vmd")
    pos, _, _ = world_positions(motion)
    grid = read_grid(data_dir / "reference_beats" / "songs__wavefile_short.beats")
    at_155 = evaluate_motion(motion, grid, 155, positions=pos)
    at_160 = evaluate_motion(motion, grid, 160, positions=pos)
    assert abs(at_155["beat_lag"]) <= 1
    assert at_160["beat_lag"] == pytest.approx(at_155["beat_lag"] - 5, abs=1)
    assert at_160["beat_align_at_lag"] > at_160["beat_align"]


def test_fid_against_own_bars_is_zero_and_other_dance_is_not(wavefile, data_dir):
    from gpchoreo.measure.evaluate import bar_features, motion_bar_features
    motion, grid, pos = wavefile
    own = bar_features(pos[START:], 30.0, np.asarray(grid.bars))
    r = evaluate_motion(motion, grid, START, duration=CROP, positions=pos, reference_features=own)
    assert r["fid_k"] == pytest.approx(0.0, abs=1e-6)
    other = load_motion(data_dir / "dances" / "galaxias" / "galaxias_miku_v2.vmd").frames(0, 900)
    ref = motion_bar_features(other, BeatGrid.from_bpm(120, 0.5, 4, 30.0))
    r2 = evaluate_motion(motion, grid, START, duration=CROP, positions=pos, reference_features=ref)
    assert r2["fid_k"] > 1.0


# ----------------------------------------------------------------------------- synthetic

def test_music_time_is_shifted_by_audio_start_frame():
    # Speed zeros on the beats in audio time; the song starts at frame 45. Evaluating with the
    # right audio_start_frame hits every beat; a half-beat error hits none.
    grid = BeatGrid.from_bpm(120, 0.5, 4, 12.0)
    m = swing_motion(0.5, 0.5, 45, 12.0)
    right = evaluate_motion(m, grid, 45, duration=12.0)
    wrong = evaluate_motion(m, grid, 45 + 8, duration=12.0)
    assert right["beat_align"] > 0.9
    assert wrong["beat_align"] < 0.1
    assert right["beat_lag"] == 0 and right["beat_align_at_lag"] == right["beat_align"]
    # as if the song started 4 frames later: the dance hits 4 frames before its beats; 8 frames
    # later is more than half a beat (15 frames), so the nearest beat is 7 frames ahead
    early = evaluate_motion(m, grid, 45 + 4, duration=12.0)
    assert early["beat_lag"] == -4 and early["beat_align_at_lag"] > 0.9
    assert wrong["beat_lag"] == 7
    # a motion made of one repeated move: joins as smooth as the inside
    assert right["accel_ratio_p99"] == pytest.approx(1.0, abs=0.15)


def test_length_mismatch_warns_and_evaluates_overlap(capsys):
    grid = BeatGrid.from_bpm(120, 0.5, 4, 60.0)
    m = swing_motion(0.5, 0.5, 0, 12.0)
    r = evaluate_motion(m, grid, 0, duration=60.0)
    err = capsys.readouterr().err
    assert "warning" in err and err.count("\n") == 1
    assert r["seconds"] == pytest.approx(12.0, abs=0.1)
    assert r["n_music_beats"] == pytest.approx(24, abs=1)


def test_still_motion_is_a_clear_error():
    grid = BeatGrid.from_bpm(120, 0.5, 4, 10.0)
    with pytest.raises(ParameterError, match="no moving bones"):
        evaluate_motion(Motion.rest(["センター", "上半身"], 301), grid, 0, duration=10.0)


def test_no_beat_in_overlap_is_a_clear_error():
    grid = BeatGrid(30.0 + 0.5 * np.arange(20), np.arange(20) % 4 + 1)  # beats only from 30 s on
    with pytest.raises(NoBeatError, match="no beat"):
        evaluate_motion(swing_motion(0.5, 0.5, 0, 10.0), grid, 0, duration=10.0)


# ----------------------------------------------------------------------------- CLI

def test_cli_json_has_every_metric(data_dir, capsys):
    vmd = data_dir / "dances" / "wavefile" / "wavefile_v2.vmd"
    song = data_dir / "songs" / "wavefile_short.mp3"
    rc = main(["evaluate", str(vmd), "--audio", str(song), "--audio-start-frame", str(START),
               "--bpm", "134.6", "--offset", "0.23", "--json"])
    out = capsys.readouterr().out
    assert rc == 0
    doc = json.loads(out)
    assert set(doc["metrics"]) == set(METRICS) - {"fid_k", "distinct_clusters"}
    assert all(np.isfinite(v) for v in doc["metrics"].values())
    assert isinstance(doc["metrics"]["beat_lag"], int) and "early" in doc["descriptions"]["beat_lag"]


@pytest.mark.parametrize("argv, needle", [
    (["evaluate", "missing.vmd", "--audio", "{song}"], "missing.vmd"),
    (["evaluate", "{vmd}", "--audio", "{vmd}"], "wavefile_v2.vmd"),
    (["evaluate", "--audio", "{song}"], "DANCE"),
    (["evaluate", "{vmd}", "--system", "paper", "--audio", "{song}"], "not both"),
    (["evaluate", "--system", "random-bars", "--audio", "{song}"], "--corpus"),
    (["evaluate", "{vmd}", "--audio", "{song}", "--audio-start-frame", "-3"], "audio-start-frame"),
])
def test_cli_bad_input_one_line_exit_2(data_dir, capsys, argv, needle):
    vmd = data_dir / "dances" / "wavefile" / "wavefile_v2.vmd"
    song = data_dir / "songs" / "wavefile_short.mp3"
    argv = [a.format(vmd=vmd, song=song) for a in argv]
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and needle in err


def test_cli_table_says_early(data_dir, capsys):
    vmd = data_dir / "dances" / "wavefile" / "wavefile_v2.vmd"
    song = data_dir / "songs" / "wavefile_short.mp3"
    beats = data_dir / "reference_beats" / "songs__wavefile_short.beats"
    rc = main(["-q", "evaluate", str(vmd), "--audio", str(song), "--audio-start-frame", "160", "--beats", str(beats)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "beat_lag" in out and "beat_align_at_lag" in out
    assert "frames (0.17 s) before the music's beats (lag -5)" in out
