"""End to end: dances from the built-in style land on the song's beats (issue 10).

Songs with their reference (madmom) grid from ../shared/data/reference_beats, as `gpchoreo dance --beats`;
the lag is :func:`gpchoreo.measure.metrics.beat_lag` (< 0 = the dance hits before the music). The whole
list of songs, and a style trained on the whole corpus, are in benchmarks/lag.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from gpchoreo.io.beats import read_beats
from gpchoreo.learn.style import load_default_style
from gpchoreo.make.synth import synthesize
from gpchoreo.measure.evaluate import evaluate_motion


def _period_frames(data_dir, name):
    grid = read_beats(data_dir / "reference_beats" / f"{name}.beats")
    return float(np.median(np.diff(grid.times))) * 30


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


@pytest.mark.xfail(strict=True, reason="issue 10 not done: the built-in style (16 moves from 5 dances) dances 1-3 "
                                       "frames early; its lag follows its few largest moves (benchmarks/lag.py)")
def test_wavefile_short_dance_is_on_the_beat(data_dir):
    # the real WAVEFILE dance scores BAS 0.250 on this grid at its offset 155
    res = _lags(data_dir, "songs__wavefile_short", (0, 1, 2))
    assert all(abs(lag) <= 1 for lag, _ in res), res
    assert all(bas > 0.26 for _, bas in res), res


def test_waltz_is_danced_on_its_beats_like_a_four_four_song(data_dir):
    # 3/4 bars played by 4-beat moves. Spread evenly over a 4-beat move, a waltz's beats fell between
    # the move's hits: the built-in style was 5 frames early on wavefile_short and 5 late on this
    # waltz (BAS 0.18): 0.6 beat apart. Played beat by beat, the waltz is danced like the 4/4 song
    # (a move's timing scales with the beat, so the lags are compared in beats).
    waltz = _lags(data_dir, "songs_more__ballroom_W_15", (0, 1))
    four = _lags(data_dir, "songs__wavefile_short", (0, 1))
    pw = _period_frames(data_dir, "songs_more__ballroom_W_15")
    p4 = _period_frames(data_dir, "songs__wavefile_short")
    for (lw, bw), (l4, _) in zip(waltz, four):
        assert abs(lw / pw - l4 / p4) <= 0.15, (waltz, four)
        assert bw > 0.25, waltz
