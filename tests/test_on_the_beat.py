"""End to end: dances from the built-in style land on the song's beats (issue 10).

Songs with their reference (madmom) grid from ../shared/data/reference_beats, as `gpchoreo dance --beats`;
the lag is :func:`gpchoreo.measure.beat_metrics.beat_lag` (< 0 = the dance hits before the music). The whole
list of songs, and a style trained on the whole corpus, are in benchmarks/lag.py.
"""

from __future__ import annotations

import copy
import functools

import numpy as np

from gpchoreo.music.beatgrid import read_grid
from gpchoreo.learn.style import load_default_style
from gpchoreo.make.options import DanceOptions
from gpchoreo.make.synth import synthesize
from gpchoreo.measure.evaluate import evaluate_motion


def _period_frames(data_dir, name):
    grid = read_grid(data_dir / "reference_beats" / f"{name}.beats")
    return float(np.median(np.diff(grid.times))) * 30


def _lags(data_dir, name, seeds):
    return [_lag(data_dir, name, seed) for seed in seeds]


@functools.lru_cache(maxsize=None)
def _lag(data_dir, name, seed):
    """Beat lag and alignment of the built-in style's dance on a reference grid (shared by the tests)."""
    grid = read_grid(data_dir / "reference_beats" / f"{name}.beats")
    duration = float(grid.times[-1]) + 0.5
    motion, _ = synthesize(load_default_style(), grid, duration, DanceOptions(seed=seed))
    r = evaluate_motion(motion, grid, 0, duration=duration)
    return r["beat_lag"], r["beat_align"]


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


def test_each_move_is_played_with_its_pauses_on_the_beats(data_dir):
    # Each move pauses where its real bars paused, up to 7 frames off the beat (benchmarks/lag.py
    # --moves); move_phase_shifts plays it shifted so that its pauses fall on the beats. The built-in
    # style's largest move families, as learned and put a third of a beat off, must all land within a
    # frame when aligned; unaligned, some are 2 or more frames off: the test can fail.
    from gpchoreo.make.members import MemberOptions

    grid = read_grid(data_dir / "reference_beats" / "ballroom_songs__C_2__audio.beats").crop(0.0, 40.0)
    style = load_default_style()
    sizes = np.bincount(style.member_cluster, minlength=style.n_clusters)
    big = np.argsort(-sizes)[:3]
    off = copy.deepcopy(style)
    P = style.member_curves.shape[1]
    fam = np.isin(style.member_cluster, big)
    off.member_curves[fam] = np.roll(style.member_curves[fam], P // 12, axis=1)   # a third of a beat in 4/4
    # a member per bar, without the member choice's preference for bars that pause on their beats
    # or the energy scale, which would hide what the shift alone does
    no_pref = MemberOptions(beat=0.0)
    lags = {}
    for name, st in (("as learned", style), ("a third of a beat off", off)):
        for align in (True, False):
            for k in big:
                pins = {b + 1: int(k) for b in range(grid.n_bars)}
                motion, _ = synthesize(st, grid, 40.0, DanceOptions(pins=pins, max_repeat=grid.n_bars,
                                                                    align_moves=align, member_options=no_pref,
                                                                    energy=None))
                lags[name, align, int(k)] = evaluate_motion(motion, grid, 0, duration=40.0)["beat_lag"]
    assert all(abs(v) <= 1 for (_, a, _), v in lags.items() if a), lags
    assert sum(abs(v) >= 2 for (_, a, _), v in lags.items() if not a) >= 2, lags
