"""Bar lines that must not slip by a beat after a break or a short bar (issue 21, round 3): songs rendered
here with a known grid, tracked by the default tracker (music/tracking.py, music/meter.py)."""

from __future__ import annotations

import mir_eval
import numpy as np
import pytest

from gpchoreo.music.meter import bar_positions
from gpchoreo.music.tracking import bridge_quiet, track_beats


def band_song(bars, bpm: float, sr: int = 22050, seed: int = 0):
    """A band in numpy: a kick on beats 1 and 3 (louder on 1), a noise snare on 2 and 4, a bass root and a
    held triad that change on every bar line (a four-bar progression).

    Parameters
    ----------
    bars : list of (int, bool)
        Each bar's length in beats and whether the drums play in it.
    bpm : float
        Tempo.

    Returns
    -------
    samples : ndarray (n,) float32
    times : ndarray (n_beats,)
        The true beats, seconds.
    numbers : ndarray (n_beats,)
        Their places in the bar (1 = beat 1).
    """
    rng = np.random.default_rng(seed)
    period = 60.0 / bpm
    y = np.zeros(int((sum(b for b, _ in bars) * period + 2.0) * sr), np.float32)
    tk = np.arange(int(0.15 * sr)) / sr
    kick = np.sin(2 * np.pi * 55 * tk) * np.exp(-tk * 25)
    noise = np.diff(rng.standard_normal(int(0.12 * sr) + 2), n=2)
    snare = 0.25 * noise / noise.std() * np.exp(-np.arange(noise.size) / (0.03 * sr))
    times, numbers, t0 = [], [], 0.5
    for k, (beats, drums) in enumerate(bars):
        root = 110.0 * 2 ** ((0, 5, 7, 3)[k % 4] / 12)
        a, b = int(t0 * sr), int((t0 + beats * period) * sr)
        tt = np.arange(b - a) / sr
        env = np.minimum(1.0, tt / 0.01) * np.exp(-tt * 0.8)
        y[a:b] += 0.35 * np.sin(np.pi * root * tt) * env
        for ratio in (1.0, 1.26, 1.5):
            y[a:b] += 0.08 * np.sin(4 * np.pi * root * ratio * tt) * env
        for j in range(beats):
            times.append(t0 + j * period)
            numbers.append(j + 1)
            if drums:
                i = int(times[-1] * sr)
                hit = kick * (0.8 if j == 0 else 0.5) if j % 2 == 0 else snare
                y[i:i + hit.size] += hit
        t0 += beats * period
    return y, np.array(times), np.array(numbers)


def _downbeat_f(grid, times, numbers, lo: float, hi: float = np.inf) -> float:
    """Downbeat F of ``grid`` against the true bar lines between ``lo`` and ``hi`` seconds."""
    truth = times[numbers == 1]
    ours = grid.downbeats
    return mir_eval.beat.f_measure(truth[(truth > lo) & (truth < hi)], ours[(ours > lo) & (ours < hi)])


def test_bar_line_follows_an_inserted_two_four_bar():
    """24 bars of 4/4, one bar of 2/4, 24 bars of 4/4: the bar lines after the short bar are two beats
    later than one bar phase for the song would put them. One phase for the song got 0.04 there."""
    bpm = 120.0
    y, times, numbers = band_song([(4, True)] * 24 + [(2, True)] + [(4, True)] * 24, bpm)
    grid = track_beats(y, 22050)
    short_bar = 0.5 + 96 * 60 / bpm
    assert _downbeat_f(grid, times, numbers, 0.0, short_bar - 0.1) >= 0.95
    assert _downbeat_f(grid, times, numbers, short_bar + 0.1) >= 0.95


@pytest.mark.parametrize("bpm", [105.0, 128.0])
def test_bar_line_keeps_its_phase_across_a_quiet_break(bpm):
    """Eight or sixteen bars of a quiet held note (no onset at all) in a 105 or 128 BPM song: the beat path
    ran free through it at its period rounded to whole frames and came out a beat short (105 BPM, 8 bars)
    or long (128 BPM, 16 bars), and every later bar line was a beat off (downbeat F 0 after the break).
    The beats across the break are as many as the tempo gives and the bar lines after it are beat 1."""
    for n_break in (8, 16):
        bars = [(4, True)] * 24 + [(4, False)] * n_break + [(4, True)] * 24
        y, times, numbers = band_song(bars, bpm)
        period, sr = 60 / bpm, 22050
        a, b = 0.5 + 96 * period, 0.5 + (96 + 4 * n_break) * period
        tt = np.arange(int(b * sr) - int(a * sr)) / sr
        y[int(a * sr):int(b * sr)] = 0.05 * np.sin(2 * np.pi * 220 * tt) * np.minimum(1, tt / 0.5)
        grid = track_beats(y, sr)
        inside = grid.times[(grid.times > a) & (grid.times < b)]
        assert inside.size == 4 * n_break, (bpm, n_break, inside.size)
        assert mir_eval.beat.f_measure(times, grid.times) >= 0.97, (bpm, n_break)
        assert _downbeat_f(grid, times, numbers, b) >= 0.95, (bpm, n_break)


def test_bridge_quiet_respaces_only_inner_quiet_runs():
    """A quiet run between heard beats gets evenly spaced beats at the period around it (here 11 beats 0.5 s
    apart where the path had put 10, 0.55 s apart: a beat lost); a quiet run at an end is left alone."""
    fps = 100.0
    t = np.concatenate([np.arange(20) * 0.5, 9.5 + np.cumsum(np.full(10, 0.55)), 15.5 + np.arange(20) * 0.5])
    env = np.zeros(int(30 * fps))
    for x in np.concatenate([t[:20], t[-20:]]):
        env[int(round(x * fps))] = 1.0
    out = bridge_quiet(t, env, fps)
    np.testing.assert_allclose(out, np.arange(out.size) * 0.5, atol=1e-9)
    assert out.size == 51
    short = t[:40].copy()
    env2 = np.zeros_like(env)
    for x in short[:-3]:  # the last three beats quiet: at an end, not inner
        env2[int(round(x * fps))] = 1.0
    np.testing.assert_array_equal(bridge_quiet(short, env2, fps), short)


def test_bar_positions_change_only_when_the_cue_pays():
    """A downbeat cue with beat 1 on place 0 for 30 bars, then (a beat lost) on place 3 for 30 bars: the
    path changes once, at the lost beat. The same cue with noise and no change, and a one-bar blip,
    give no change at all (None: the song's one phase)."""
    rng = np.random.default_rng(0)
    first = np.tile([1.0, -0.3, 0.0, -0.3], 30)
    cue = np.concatenate([first, np.tile([1.0, -0.3, 0.0, -0.3], 30)[1:]])  # beat 120 (place 0) lost
    cue = cue + 0.3 * rng.standard_normal(cue.size)
    pos = bar_positions(cue, 4, 0)
    assert pos is not None
    # the change falls in the bar before the lost beat (its beats 2-4 are weak on either phase)
    np.testing.assert_array_equal(pos[:117], np.arange(117) % 4)
    np.testing.assert_array_equal(pos[120:], (np.arange(120, cue.size) + 1) % 4)
    for seed in range(8):
        plain = np.tile([1.0, -0.3, 0.0, -0.3], 60) + 0.6 * np.random.default_rng(seed).standard_normal(240)
        plain[100:104] = [-0.3, 1.0, -0.3, 0.0]  # one bar that looks a beat late
        assert bar_positions(plain, 4, 0) is None, seed


def test_the_downbeat_shift_hints_are_counted_from_the_bar_lines_the_grid_has():
    """Where the bar phase changes mid-song, --downbeat-shift k moves the grid's own bar lines k beats later
    in every stretch: the hints are ranked by the downbeat cue of exactly the beats that become beat 1, not
    by the whole-song phase scores, which mix the stretches."""
    from gpchoreo.music.beatgrid import BeatGrid
    from gpchoreo.music.meter import MeterChoice
    from gpchoreo.music.tracking import _downbeat_shifts

    n = 80
    pos = np.concatenate([np.arange(40) % 4, (np.arange(40, n) + 1) % 4])   # a beat lost at beat 40
    cue = np.where(pos == 0, 1.0, np.where(pos == 2, 0.6, np.where(pos == 3, 0.3, 0.0)))
    lines = np.flatnonzero(pos == 0)
    signed = {0: 0, 1: 1, 2: 2, 3: -1}                                     # the hint naming place k
    became = {k: (lines + s)[(lines + s >= 0) & (lines + s < n)] for k, s in signed.items()}
    shift = np.array([cue[became[k]].mean() for k in range(4)])
    choice = MeterChoice(meter=4, phase=0, meter_margin=0.0, phase_margin=0.0,
                         phase_scores=np.array([cue[p::4].mean() for p in range(4)]), shift_scores=shift,
                         positions=pos)
    hints = _downbeat_shifts(choice)
    assert hints == (2, -1, 1)                 # beat 1 onto places 2, 3, 1 of the tracked bars
    grid = BeatGrid(np.arange(n) * 0.5, choice.numbers(n))
    for k in hints:
        moved = np.flatnonzero(grid.shift_downbeat(k).beat_numbers == 1)
        np.testing.assert_array_equal(moved[moved >= 4], became[k % 4][became[k % 4] >= 4])
