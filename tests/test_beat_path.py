"""The numpy beat path (music/beat_path.py) gives librosa's beat frames, and does not import librosa.beat."""

import subprocess
import sys

import numpy as np
import pytest

from gpchoreo.io.audio import load_audio
from gpchoreo.music import features, tempo, tracking
from gpchoreo.music.beat_path import beat_frames
from gpchoreo.music.offbeat import offbeat_check


def _librosa_frames(env, bpm, fps, trim=True):
    import librosa.beat

    _, frames = librosa.beat.beat_track(onset_envelope=env, sr=int(round(fps * features.HOP)), hop_length=features.HOP,
                                        bpm=bpm, tightness=tracking.TIGHTNESS, trim=trim, units="frames")
    return frames


@pytest.mark.parametrize("song, start", [("songs/wavefile_short.mp3", 0.0),
                                         ("songs_more/ballroom_W_4.mp3", 40.0),
                                         ("songs_more/vibe_ace.ogg", 21.3)])
def test_same_frames_as_librosa_on_real_songs(data_dir, song, start):
    y, sr = load_audio(str(data_dir / song), max_duration=start + 30.0)   # decode only the excerpt
    y = y[int(start * sr):]
    feat = features.compute_features(y, sr)
    env = feat.onset + feat.low
    bpm, _ = tempo.estimate_tempo(env, feat.fps)
    per_frame = tempo.local_tempo(env, feat.fps, bpm, (60.0, 200.0))
    # the song's one tempo, a tempo per frame (a slow drift, as local_tempo gives for a DJ mix) and no trim
    drift = bpm * np.linspace(0.97, 1.03, env.size)
    for bpm_at, trim in ((bpm, True), (per_frame, True), (drift, True), (bpm, False)):
        ours = beat_frames(env, bpm_at, feat.fps, tracking.TIGHTNESS, trim)
        assert ours.size > 20
        np.testing.assert_array_equal(ours, _librosa_frames(env, bpm_at, feat.fps, trim))


def test_click_track_beats_and_edges():
    fps = 22050 / 512
    env = np.zeros(int(20 * fps))
    clicks = np.round(np.arange(1.0, 19.0, 0.5) * fps).astype(int)    # 120 BPM from 1 s
    env[clicks] = 1.0
    env += 1e-3
    ours = beat_frames(env, 120.0, fps)
    np.testing.assert_array_equal(ours, _librosa_frames(env, 120.0, fps))
    assert np.all(np.min(np.abs(ours[:, None] - clicks[None, :]), axis=1) <= 1)
    assert beat_frames(np.zeros(100), 120.0, fps).size == 0


def test_tracking_does_not_import_librosa_beat(tmp_path):
    """The point of the module: ``librosa.beat`` compiles an uncached numba function on import (~1.4 s)."""
    code = ("import sys, numpy as np; from gpchoreo.music.tracking import track_beats; "
            "sr = 22050; t = np.arange(12 * sr) / sr; y = (np.sin(2 * np.pi * 220 * t) * (np.mod(t, 0.5) < 0.05))"
            ".astype(np.float32); track_beats(y, sr); print('librosa.beat' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


FPS = 22050 / 512


def _off(frames, clicks, tol=2):
    """How many of ``frames`` are more than ``tol`` frames from every click."""
    return int(np.sum(np.min(np.abs(frames[:, None] - clicks[None, :]), axis=1) > tol))


def test_steady_path_keeps_the_phase_through_a_syncopated_stretch():
    """Beats loud and half-way points soft, except 12 beats where the half-way points are loud: librosa's
    path slips onto them and back; the steady path, at the first path's own period, does not."""
    from gpchoreo.music.beat_path import steady_beat_frames

    env = np.full(int(60 * FPS), 1e-3)
    beats = np.arange(1.0, 59.0, 0.5)
    on = np.round(beats * FPS).astype(int)
    off = np.round((beats + 0.25) * FPS).astype(int)
    env[on], env[off] = 1.0, 0.3
    stretch = (beats > 25) & (beats < 31)
    env[on[stretch]], env[off[stretch]] = 0.2, 1.0
    first = beat_frames(env, 120.0, FPS, tracking.TIGHTNESS)
    assert _off(first, on) >= 6          # the slip this step is for (if librosa's path changes, revisit)
    steady = steady_beat_frames(env, first, tracking.STEADY_TIGHTNESS, tracking.STEADY_WINDOW)
    assert _off(steady, on) == 0
    assert abs(steady.size - first.size) <= 1
    assert steady[-1] == first[-1]       # it ends on the first path's last beat


def test_steady_path_follows_a_tempo_ramp():
    """100 -> 145 BPM over a minute: the first path follows it, so does the steady path (its period is the
    first path's, measured locally); the same tightness against one song tempo does not."""
    from gpchoreo.music.beat_path import steady_beat_frames

    period = 60.0 / np.linspace(100.0, 145.0, 200)
    t = 1.0 + np.concatenate([[0.0], np.cumsum(period)])
    clicks = np.round(t[t < 58.0] * FPS).astype(int)
    env = np.full(int(60 * FPS), 1e-3)
    env[clicks] = 1.0
    first = beat_frames(env, 120.0, FPS, tracking.TIGHTNESS)
    steady = steady_beat_frames(env, first, tracking.STEADY_TIGHTNESS, tracking.STEADY_WINDOW)
    assert _off(first, clicks) == 0 and _off(steady, clicks) == 0
    assert steady.size >= clicks.size - 1
    assert _off(beat_frames(env, 120.0, FPS, tracking.STEADY_TIGHTNESS), clicks) > 10


def test_steady_path_edge_cases():
    from gpchoreo.music.beat_path import steady_beat_frames

    np.testing.assert_array_equal(steady_beat_frames(np.ones(50), np.array([10]), 400, 32), [10])
    assert steady_beat_frames(np.zeros(100), np.array([10, 30]), 400, 32).size == 2


def test_undo_slips_takes_only_inner_other_lane_stretches():
    from gpchoreo.music.beat_path import _undo_slips

    p = 20
    lane = np.arange(50) * p + 100
    slipped = lane.copy()
    slipped[20:30] += p // 2                                    # 10 beats on the other lane, then back
    np.testing.assert_array_equal(_undo_slips(slipped, lane), lane)
    intro = lane.copy()
    intro[:10] -= p // 2                                        # an intro on the other lane: no phase before it
    np.testing.assert_array_equal(_undo_slips(intro, lane), intro)
    moved = lane.copy()
    moved[25:] += p // 2                                        # the first path moves over to a new phase for good;
    stiff = moved.copy()                                        # the stiffer path follows a few beats later
    stiff[25:29] = lane[25:29] + np.array([2, 4, 6, 8])
    np.testing.assert_array_equal(_undo_slips(moved, stiff), moved)


def test_mean_shifts_finds_a_shift_and_not_noise():
    from gpchoreo.music.offbeat import mean_shifts

    rng = np.random.default_rng(3)
    noise = rng.normal(0.0, 1.0, 400)
    assert mean_shifts(noise, 16) == []
    step = noise.copy()
    step[160:280] += 1.5                 # a stretch of 120 beats with another mean
    cuts = mean_shifts(step, 16)
    assert len(cuts) == 2
    assert abs(cuts[0] - 160) <= 8 and abs(cuts[1] - 280) <= 8
    assert all(c % 4 == 0 for c in cuts)
    # too short for two parts of min_len; a constant series has no noise to test against
    assert mean_shifts(step[:20], 16) == [] and mean_shifts(np.ones(100), 16) == []


def test_lane_move_sees_a_half_beat_slip_not_drift():
    from gpchoreo.music.offbeat import lane_move

    k = np.arange(80, dtype=np.float64)
    steady = 0.5 * k
    assert abs(lane_move(steady, 40)) < 0.01
    drift = np.cumsum(np.linspace(0.5, 0.56, 80))       # a 12 % accelerando
    assert abs(lane_move(drift, 40)) < 0.1
    slipped = steady.copy()
    slipped[40:] -= 0.25                                 # half a beat early from beat 40 on
    slipped[38:42] -= np.array([0.05, 0.1, 0.0, 0.0])    # spread over a few intervals
    assert abs(abs(lane_move(slipped, 40)) - 0.5) < 0.05
    assert lane_move(steady, 2) is None


def _pulse_features(beat_times, off_times, fps=40.0, dur=None):
    n = int((dur or beat_times[-1] + 1.0) * fps)
    low = np.random.default_rng(0).uniform(0.0, 0.3, n)   # other notes, anywhere
    for t, a in [(b, 1.0) for b in beat_times] + [(o, 0.2) for o in off_times]:
        i = int(round(t * fps))
        if i < n:
            low[i] += a
    z = np.zeros(n)
    return features.Features(onset=low.copy(), low=low, high=z, chroma=None, bass=None, rms=z, level=z,
                             fps=fps, duration=n / fps)


@pytest.mark.parametrize("start,shift", [(20, 0.25), (62, 0.25), (63, -0.25), (100, -0.25)])
def test_offbeat_check_mends_a_slipped_stretch_only(start, shift):
    true = 0.5 * np.arange(160) + 0.5                     # kick on every beat, a weak note between
    feat = _pulse_features(true, true + 0.25)
    # a path that slipped onto the off-beats for 60 beats and came back (the cuts fall inside blocks of
    # the shift test: they must move to the path's own moves)
    path = true.copy()
    path[start:start + 60] += shift
    path = np.sort(path[np.concatenate([[True], np.diff(path) > 0.1])])
    out = offbeat_check(feat, path)
    assert np.all(np.diff(out) > 0) and out.size >= 159
    assert np.all(np.min(np.abs(out[:, None] - true[None, :]), axis=1) < 0.03)
    # a steady path on the beats, through a section whose bass is on the off-beats: left alone
    loud_off = np.concatenate([true[:60], true[120:]])
    feat2 = _pulse_features(loud_off, np.concatenate([true[:60] + 0.25, true[60:120] + 0.25 * 1.0]),
                            dur=true[-1] + 1.0)
    feat2.low[[int(round((t + 0.25) * 40)) for t in true[60:120]]] = 1.5
    steady = offbeat_check(feat2, true)
    np.testing.assert_array_equal(steady, true)
