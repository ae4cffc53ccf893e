"""The beat path holds its lane where the onsets move to the off-beats for a stretch (music/beat_lanes.py),
and the tempo comb does not halve the tempo of a two-bar loop (music/tracking.py, issue 9 round 5)."""

import numpy as np
import pytest
from scipy.signal import butter, sosfilt

from gpchoreo.music import tracking
from gpchoreo.music.beat_lanes import band_contrast, merge_lanes
from gpchoreo.music.tracking import estimate_tempo, track_beats

SR = 22050


def _burst(freq, seconds, decay):
    t = np.arange(int(seconds * SR)) / SR
    return np.sin(2 * np.pi * freq * t) * np.exp(-decay * t)


def slip_song(seed, bpm=120.0, seconds=40.0, stretch=(14.0, 26.0), tick=0.15, chop=1.5, chop_outside=0.6):
    """A kick and a high tick on every beat, a band-passed noise chop (400-4000 Hz) half-way between them.

    Inside ``stretch`` the kick stops and the chop gets louder: the onset envelope then favours the off-beats,
    while the tick (6-7 kHz, above the chop) stays on the beats. Returns (audio, beat times)."""
    rng = np.random.default_rng(seed)
    n = int(seconds * SR)
    y = np.zeros(n)
    period = 60.0 / bpm
    kick = _burst(60.0, 0.25, 18.0) + 0.5 * _burst(110.0, 0.25, 40.0)
    hat = _burst(6000.0, 0.04, 80.0) + _burst(7000.0, 0.04, 80.0)
    sos = butter(8, [400.0, 4000.0], btype="band", fs=SR, output="sos")
    m = int(0.12 * SR)
    beats = np.arange(0.5, seconds - 0.5, period)
    for b in beats:
        a = int(b * SR)
        inside = stretch[0] <= b < stretch[1]
        if not inside:
            y[a:a + kick.size] += 0.8 * kick[: n - a]
        y[a:a + hat.size] += tick * hat[: n - a]
        o = int((b + period / 2) * SR)
        if o < n:
            c = sosfilt(sos, rng.standard_normal(m)) * np.exp(-25.0 * np.arange(m) / SR)
            y[o:o + m] += (chop if inside else chop_outside) * c[: n - o]
    return (0.5 * y / np.abs(y).max()).astype(np.float32), beats


def _share_on(times, ref):
    return float(np.mean([np.min(np.abs(times - x)) < 0.07 for x in ref]))


@pytest.mark.parametrize("seed", [0, 1])
def test_half_beat_stretch_is_held(seed, monkeypatch):
    y, ref = slip_song(seed)
    inside = ref[(ref >= 14.0) & (ref < 26.0)]
    outside = ref[(ref < 13.0) | (ref > 27.0)]
    grid = track_beats(y, SR)
    # the tracker keeps the beats through the stretch (a beat at each end may fall where the paths meet)
    assert _share_on(grid.times, inside) >= 0.8
    assert _share_on(grid.times, outside) >= 0.95
    # ... where the first path alone (the tracker before beat_lanes) slides onto the off-beats
    monkeypatch.setattr(tracking, "merge_lanes", lambda first, second: first)
    naive = track_beats(y, SR)
    assert _share_on(naive.times, inside) < 0.2
    assert _share_on(naive.times + 0.25, inside) > 0.8


def test_merge_takes_long_runs_on_the_other_lane_only():
    period = 0.5
    truth = np.arange(40) * period
    first = truth.copy()
    first[10:20] += period / 2            # the first path slipped for 10 beats
    second = truth.copy()
    second[30:32] += period / 2           # the second path bends for 2 beats where the first is right
    merged = merge_lanes(first, second)
    assert np.allclose(merged, truth)     # the long run is taken from the second path, the short one is not
    # nothing on the other lane: the first path comes back unchanged
    assert np.array_equal(merge_lanes(truth, truth + 0.01), truth)


def test_band_contrast_weights_the_band_that_carries_the_beats():
    fps = 50.0
    rng = np.random.default_rng(3)
    n = 2000
    bands = rng.random((8, n))
    beats = np.arange(20, n - 20, 25) / fps
    bands[5, (beats * fps).astype(int)] += 5.0                    # group 5 on the beats
    bands[2, ((beats[:-1] + 0.25) * fps).astype(int)] += 5.0      # group 2 half-way between
    w = band_contrast(bands, beats, fps)
    assert w[5] > 0.5 and w[2] < -0.5                             # for the beats / for the off-beats
    assert np.all(np.abs(np.delete(w, [2, 5])) < 0.3)             # the rest is noise


def _loop_envelope(seed, bpm=130.0, seconds=30.0, n_random=16):
    """Onset envelope of a two-bar loop repeated exactly: eight beats at ``bpm`` plus ``n_random`` onsets at
    random times inside the loop."""
    rng = np.random.default_rng(seed)
    fps = SR / tracking.HOP
    n = int(seconds * fps)
    period = 60.0 / bpm * fps
    length = 8 * period
    times = np.concatenate([np.arange(8) * period, rng.uniform(0, length, n_random)])
    amps = np.concatenate([np.ones(8), rng.uniform(0.5, 2.0, n_random)])
    env = np.zeros(n)
    for r in range(int(n / length) + 1):
        for t, a in zip(times + r * length, amps):
            i = int(round(t))
            if i < n - 1:
                env[i] += a
                env[i + 1] += 0.5 * a
    return env + 0.05 * rng.random(n), fps


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_two_bar_loop_keeps_its_tempo(seed, monkeypatch):
    env, fps = _loop_envelope(seed)
    assert estimate_tempo(env, fps)[0] == pytest.approx(130.0, rel=0.02)
    # the comb over 1..4 periods only (before) reached the loop's length at half the tempo, not at the tempo
    comb = tracking._comb
    monkeypatch.setattr(tracking, "_comb", lambda r, lags, span=None: comb(r, lags))
    assert estimate_tempo(env, fps)[0] == pytest.approx(65.0, rel=0.02)
