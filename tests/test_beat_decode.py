"""The beat and bar decoders on synthetic activations (issue 21)."""

import mir_eval
import numpy as np
import pytest

from gpchoreo.errors import NoBeatError
from gpchoreo.music.beat_decode import decode, decode_bars, decode_beats, tempo_periods

FPS = 100


def _pulses(times, n, rng, width=1.5, noise=0.1, height=0.9):
    t = np.arange(n) / FPS
    a = np.zeros(n)
    for b in times:
        a = np.maximum(a, height * np.exp(-0.5 * ((t - b) * FPS / width) ** 2))
    return np.clip(a + noise * rng.random(n), 0, 1)


def test_tempo_periods_cover_the_range():
    taus = tempo_periods(100, (60, 180), 50)
    assert taus[0] <= 100 * 60 / 180 + 1 and taus[-1] >= 100 * 60 / 60 - 1
    assert np.all(np.diff(taus) > 0)


def test_steady_beats_with_noise_and_a_missing_beat():
    rng = np.random.default_rng(0)
    beats = 0.4 + np.arange(60) * 60 / 128
    act = _pulses(np.delete(beats, [20, 41]), int((beats[-1] + 0.3) * FPS), rng)  # two beats have no pulse
    est = decode_beats(act, FPS)
    assert mir_eval.beat.f_measure(beats, est) > 0.98


def test_ritardando_and_tempo_jump_are_followed():
    rng = np.random.default_rng(1)
    ib = np.concatenate([np.full(40, 60 / 140), 60 / np.linspace(140, 85, 30), np.full(40, 60 / 100)])
    beats = 0.5 + np.concatenate([[0], np.cumsum(ib)])
    act = _pulses(beats, int((beats[-1] + 0.3) * FPS), rng)
    est = decode_beats(act, FPS)
    assert mir_eval.beat.f_measure(beats, est) > 0.97
    # a peak-picker on the same activation with a fixed tempo would not do this: check the intervals follow
    assert abs(np.median(np.diff(est[:30])) - 60 / 140) < 0.02 and abs(np.median(np.diff(est[-30:])) - 0.6) < 0.02


def test_off_beat_distractors_do_not_win():
    rng = np.random.default_rng(2)
    beats = 0.3 + np.arange(50) * 0.5
    act = np.maximum(_pulses(beats, 2600, rng), _pulses(beats + 0.25, 2600, rng, height=0.35, noise=0))
    est = decode_beats(act, FPS)
    assert mir_eval.beat.f_measure(beats, est) > 0.98


def _down(numbers, rng, hit=0.8, miss=0.15):
    d = np.where(np.asarray(numbers) == 1, hit, miss) + 0.15 * rng.standard_normal(len(numbers))
    return np.clip(d, 0.01, 0.99)


def test_bars_meter_and_an_inserted_two_beat_bar():
    rng = np.random.default_rng(3)
    four = [1, 2, 3, 4] * 8
    numbers = np.array(four + [1, 2] + four)            # a 2/4 bar in the middle
    got = decode_bars(_down(numbers, rng), meters=(3, 4))
    np.testing.assert_array_equal(got, numbers)
    three = np.array([2, 3] + [1, 2, 3] * 15)           # a waltz starting on a pickup
    np.testing.assert_array_equal(decode_bars(_down(three, rng), meters=(3, 4)), three)


def test_one_wrong_downbeat_does_not_move_the_bar_line():
    rng = np.random.default_rng(4)
    numbers = np.array([1, 2, 3, 4] * 12)
    d = _down(numbers, rng)
    d[21] = 0.95   # a loud beat 2
    d[24] = 0.1    # a quiet downbeat
    np.testing.assert_array_equal(decode_bars(d, meters=(3, 4)), numbers)


def test_decode_gives_a_grid_and_refuses_silence():
    rng = np.random.default_rng(5)
    beats = 0.5 + np.arange(40) * 0.5
    numbers = np.tile([1, 2, 3, 4], 10)
    n = 2100
    act = np.stack([_pulses(beats, n, rng), _pulses(beats[numbers == 1], n, rng, noise=0.05)], axis=1)
    grid = decode(act, FPS, meters=(3, 4))
    assert grid.meter == 4
    assert mir_eval.beat.f_measure(beats, grid.times) > 0.98
    assert mir_eval.beat.f_measure(beats[numbers == 1], grid.downbeats) > 0.95
    with pytest.raises(NoBeatError):
        decode(np.zeros((50, 2)), FPS)


def _sync(n, meter, phase, rng, strength):
    """Per-beat DSP cues whose beat 1 is at ``phase`` by ``strength`` z units (the rest noise)."""
    is_one = (np.arange(n) - phase) % meter == 0
    cue = lambda: rng.standard_normal(n) + strength * is_one  # noqa: E731
    sync = {k: cue() for k in ("low", "change", "change_pushed", "bass_change", "bass_change_pushed", "loud")}
    sync["high"] = -cue()
    sync["chroma"] = np.abs(rng.standard_normal((n, 12)))
    sync["bass_chroma"] = np.abs(rng.standard_normal((n, 12)))
    return sync


def test_hybrid_bar_phase_weighs_the_network_against_the_dsp_cues():
    from gpchoreo.music.net_tracker import hybrid_numbers

    rng = np.random.default_rng(3)
    n, fps = 48, 100
    beats = 0.5 + 0.5 * np.arange(n)
    act = np.full((int(beats[-1] * fps) + 100, 2), 0.05)
    f = np.rint(beats * fps).astype(int)
    act[f, 0] = 0.9
    act[f[1::4], 1] = 0.9  # the network: beat 1 on the second beat
    sync = _sync(n, 4, 3, rng, 0.6)  # the DSP's cues: on the fourth, weakly
    net_only = hybrid_numbers(act, sync, beats, 4, net_weight=1.0, dsp_weight=0.0)
    dsp_only = hybrid_numbers(act, sync, beats, 4, net_weight=0.0, dsp_weight=1.0)
    assert list(net_only[:5]) == [4, 1, 2, 3, 4]
    assert list(dsp_only[:5]) == [2, 3, 4, 1, 2]
    # a network that is unsure (all beats alike) leaves the choice to the DSP's cues
    act[f, 1] = 0.3
    assert list(hybrid_numbers(act, sync, beats, 4)[:5]) == [2, 3, 4, 1, 2]


def test_beat_contrast_prefers_the_lane_of_the_pulses():
    from gpchoreo.music.net_tracker import beat_contrast

    rng = np.random.default_rng(4)
    beats = 1.0 + 0.5 * np.arange(40)
    act = np.zeros((2300, 2))
    act[:, 0] = _pulses(beats, 2300, rng)
    act[:, 0] = np.maximum(act[:, 0], 0.6 * _pulses(beats + 0.25, 2300, rng))  # off-beat eighths, weaker
    on, off = beat_contrast(act, beats), beat_contrast(act, beats + 0.25)
    assert on > 0.2 > -0.2 > off
    assert beat_contrast(act, beats[:1]) == -np.inf
