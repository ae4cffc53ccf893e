"""End to end: dances from the built-in style land on the song's beats (issue 10).

Songs with their reference (madmom) grid from ../shared/data/reference_beats, as `gpchoreo dance --beats`;
the lag is :func:`gpchoreo.measure.metrics.beat_lag` (< 0 = the dance hits before the music). The whole
list of songs, and a style trained on the whole corpus, are in benchmarks/lag.py.
"""

from __future__ import annotations

import pytest

from gpchoreo.io.beats import read_beats
from gpchoreo.learn.style import load_default_style
from gpchoreo.make.synth import synthesize
from gpchoreo.measure.evaluate import evaluate_motion


def _lags(data_dir, name, seeds):
    grid = read_beats(data_dir / "reference_beats" / f"{name}.beats")
    duration = float(grid.times[-1]) + 0.5
    style = load_default_style()
    out = []
    for seed in seeds:
        motion, _ = synthesize(style, grid, duration, seed=seed)
        r = evaluate_motion(motion, grid, 0, duration=duration)
        out.append((r["beat_lag"], r["beat_align"]))
    return out


def test_wavefile_short_dance_is_on_the_beat(data_dir):
    # the real WAVEFILE dance scores BAS 0.250 on this grid at its offset 155
    res = _lags(data_dir, "songs__wavefile_short", (0, 1, 2))
    assert all(abs(lag) <= 1 for lag, _ in res), res
    assert all(bas > 0.26 for _, bas in res), res


def test_waltz_dance_is_on_the_beat(data_dir):
    # 3/4 bars played by 4-beat moves; before the beat-by-beat mapping: lag +-5..10 frames, BAS 0.17
    res = _lags(data_dir, "songs_more__ballroom_W_15", (0, 2))
    assert all(abs(lag) <= 1 for lag, _ in res), res
    assert all(bas > 0.3 for _, bas in res), res
