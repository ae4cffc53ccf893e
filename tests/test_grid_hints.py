"""Warnings that name the fix with its numbers, and --bpm-hint that applies it (issue 9, session 7).

The tracker weighs two metrical levels of the tempo and ranks the bar-line candidates; where it is unsure,
the warning names the other level's tempo (for ``--bpm-hint``) and the other bar lines, best first (for
``--downbeat-shift``), and ``--bpm-hint`` tracks the beats at the level the user counts.
"""

import subprocess
import sys
from dataclasses import replace as dataclass_replace

import mir_eval
import numpy as np
import pytest

from gpchoreo.errors import ParameterError
from gpchoreo.io.audio import load_audio
from gpchoreo.music import tempo, tracking
from gpchoreo.music.confidence import LEVEL_WEAK, GridConfidence, doubt_explanation, doubt_warning, dotted_confidence, level_confidence
from gpchoreo.music.grid_options import HINT_SPAN, GridOptions, grid_for_song
from gpchoreo.music.meter import MeterChoice

from test_tempo_level import FPS, _envelope


@pytest.fixture(scope="module")
def song(data_dir):
    path = data_dir / "songs/wavefile_short.mp3"   # 134.6 BPM, 4/4
    y, sr = load_audio(path)
    return path, y, sr, grid_for_song(path, GridOptions(), samples=y, sr=sr)


@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_bpm_hint_tracks_the_other_level_on_the_same_beats(song, factor):
    """A hint at half (double) the tracked tempo gives that tempo, and its beats are every other beat of
    the default grid (the default's beats with one between each pair), not a metronome from 0 s."""
    path, y, sr, default = song
    hinted = grid_for_song(path, GridOptions(bpm_hint=default.tempo * factor), samples=y, sr=sr)
    assert hinted.tempo == pytest.approx(default.tempo * factor, rel=0.02)
    slow, fast = (hinted, default) if factor < 1 else (default, hinted)
    inner = (slow.times > fast.times[0] + 1.0) & (slow.times < fast.times[-1] - 1.0)
    # every beat of the slower grid is a beat of the faster one (within 100 ms: the path at 67 BPM is
    # looser than at 135, its intervals vary by +-40 ms where the 135-BPM path's do not) ...
    s = slow.times[inner]
    gap = np.abs(s[:, None] - fast.times[None, :]).min(axis=1)
    assert np.mean(gap < 0.1) > 0.9
    # ... with one beat of the faster grid between each two of them
    between = [np.sum((fast.times > a + 0.07) & (fast.times < b - 0.07)) for a, b in zip(s[:-1], s[1:])]
    assert np.mean(np.array(between) == 1) > 0.9


def test_bpm_hint_near_the_tracked_tempo_changes_nothing(song):
    path, y, sr, default = song
    hinted = grid_for_song(path, GridOptions(bpm_hint=default.tempo * 1.1), samples=y, sr=sr)
    assert mir_eval.beat.f_measure(default.times, hinted.times) > 0.97
    assert tracking.confidence_of(hinted).level == 1.0   # with the level fixed, none was weighed


@pytest.mark.parametrize("bad, says", [({"bpm_hint": 90, "bpm": 90}, "without --beats and --bpm"),
                                       ({"bpm_hint": 90, "beats": "x.beats"}, "without --beats and --bpm"),
                                       ({"bpm_hint": float("nan")}, "--bpm-hint must be a tempo"),
                                       ({"bpm_hint": 0.5}, "--bpm-hint must be a tempo")])
def test_bpm_hint_checks(bad, says):
    with pytest.raises(ParameterError, match=says):
        GridOptions(**bad)


def test_bpm_hint_range_is_a_third_of_an_octave():
    lo, hi = GridOptions(bpm_hint=120).bpm_range
    assert lo == pytest.approx(120 / HINT_SPAN) and hi == pytest.approx(120 * HINT_SPAN)
    # the double and half, 3/2 and 2/3, 4/3 and 3/4 of the hinted tempo are outside: the hint fixes the level
    assert 120 * 4 / 3 > hi and 120 * 3 / 4 < lo
    assert GridOptions().bpm_range is None


def test_bpm_hint_with_bpm_on_the_command_line_is_one_line_and_exit_2(tmp_path, data_dir):
    out = tmp_path / "d.vmd"
    done = subprocess.run([sys.executable, "-m", "gpchoreo", "-q", "dance", str(data_dir / "songs/wavefile_short.mp3"),
                           "-o", str(out), "--bpm", "120", "--bpm-hint", "60"], capture_output=True, text=True)
    assert done.returncode == 2 and not out.exists()
    assert done.stderr.strip().splitlines() == ["gpchoreo: error: --bpm-hint is a hint to the tracker: give it "
                                                "without --beats and --bpm"]


@pytest.mark.parametrize("bpm, pattern, other", [(180.0, [1.0, 0.35, 0.6, 0.35], 90.0),
                                                 (90.0, [1.0, 0.6, 0.8, 0.6], 180.0)])
def test_the_tempo_estimate_names_the_other_level_it_weighed(bpm, pattern, other):
    est = tempo.tempo_estimate(_envelope(bpm, pattern), FPS)
    assert est.bpm == pytest.approx(bpm, rel=0.02)
    assert est.other_bpm == pytest.approx(other, rel=0.03)
    assert (est.divided >= tempo.SUBDIVISION) == (bpm > other)
    assert tempo.estimate_tempo(_envelope(bpm, pattern), FPS) == (est.bpm, est.steadiness)


def test_no_other_level_when_the_double_is_out_of_range():
    est = tempo.tempo_estimate(_envelope(180.0, [1.0, 0.35, 0.6, 0.35]), FPS, bpm_range=(60.0, 150.0))
    assert est.other_bpm is None and est.divided is None
    assert level_confidence(est.divided, tempo.SUBDIVISION) == 1.0


def test_level_confidence_grows_with_the_distance_from_the_threshold():
    from gpchoreo.music.confidence import LEVEL_BAND

    values = [level_confidence(d, 0.5) for d in (0.5, 0.55, 0.65, 0.75)]
    assert values[0] == 0.0 and values[0] < values[1] < values[2] < values[3] < 1.0
    assert level_confidence(0.45, 0.5) == pytest.approx(level_confidence(0.55, 0.5))
    assert level_confidence(0.5 + LEVEL_BAND, 0.5) == 1.0 == level_confidence(-0.4, 0.5)


def _conf(**kw):
    base = {"tempo": 0.95, "meter": 0.95, "phase": 0.95, "unsure": np.zeros(4, bool)}
    return GridConfidence(**{**base, **kw})


def test_a_weak_level_is_doubtful_and_the_warning_names_the_other_tempo():
    shaky = _conf(level=LEVEL_WEAK / 2, other_bpm=176.4)
    assert shaky.doubtful and shaky.weakest() == "tempo level"
    w = doubt_warning(shaky, "song.mp3")
    assert "(tempo level 0.25); try --bpm-hint 176" in w.splitlines()[0]
    assert "  try first: --bpm-hint 176 (the other level it weighed)" in doubt_explanation(shaky, "song.mp3")
    assert f"tempo level {LEVEL_WEAK / 2:.2f}" in shaky.describe()
    # a level just above the bar is not doubtful, and does not crowd the other parts' fixes
    calm = _conf(level=LEVEL_WEAK + 0.05, other_bpm=176.4, phase=0.3)
    assert calm.weakest() == "bar phase"
    assert "--bpm-hint 176" not in doubt_warning(calm, "song.mp3")   # only named where the level is weak
    assert "--bpm-hint BPM" in doubt_warning(calm, "song.mp3").splitlines()[1]
    assert "  else:      --bpm-hint BPM (the tempo you count)" in doubt_explanation(calm, "song.mp3")
    assert "tempo level" not in _conf().describe()


def test_the_bar_phase_warning_names_the_other_bar_lines_best_first():
    w = doubt_warning(_conf(phase=0.3, downbeat_shifts=(-1, 2, 1)), "song.mp3")
    assert "try --downbeat-shift -1 (else 2 or 1)" in w.splitlines()[0]
    assert "  try first: --downbeat-shift -1 (the runner-up bar line; else 2 or 1)" in doubt_explanation(
        _conf(phase=0.3, downbeat_shifts=(-1, 2, 1)), "song.mp3")
    w3 = doubt_warning(_conf(phase=0.3, downbeat_shifts=(1, -1)), "song.mp3")
    assert "try --downbeat-shift 1 (" in w3.splitlines()[0] and "else -1)" in w3.splitlines()[0]
    assert "--downbeat-shift K" in doubt_warning(_conf(phase=0.3), "song.mp3")   # none known
    assert "--offbeat" in w.splitlines()[1] and "--explain" in w.splitlines()[1]


@pytest.mark.parametrize("scores, phase, meter, shifts", [([0.1, 0.9, 0.5, 0.2], 1, 4, (1, 2, -1)),
                                                         ([0.1, 0.9, 0.2, 0.5], 1, 4, (2, 1, -1)),
                                                         ([0.5, 0.9, 0.2, 0.1], 1, 4, (-1, 1, 2)),
                                                         ([0.8, 0.7, 0.1], 0, 3, (1, -1)),
                                                         ([0.8, 0.1, 0.7], 0, 3, (-1, 1))])
def test_downbeat_shifts_move_beat_one_onto_each_other_position_best_first(scores, phase, meter, shifts):
    sc = np.array(scores)
    choice = MeterChoice(meter=meter, phase=phase, meter_margin=0.0, phase_margin=0.1, phase_scores=sc,
                         shift_scores=sc[(phase + np.arange(meter)) % meter])
    got = tracking._downbeat_shifts(choice)
    assert got == shifts
    # checked against the grid: after shift_downbeat(k) beat 1 falls on the position ranked so
    from gpchoreo.music.beatgrid import BeatGrid

    numbers = ((np.arange(12) - phase) % meter) + 1
    ranked = np.argsort(-np.array(scores), kind="stable")[1:]
    for k, position in zip(got, ranked):
        assert BeatGrid(np.arange(12) * 0.5, numbers).shift_downbeat(k).beat_numbers[position] == 1


def test_a_real_grid_carries_the_numbers_its_warning_would_name(song):
    conf = tracking.confidence_of(song[3])
    assert sorted(k % 4 for k in conf.downbeat_shifts) == [1, 2, 3]
    assert 0.0 <= conf.level <= 1.0


def test_a_user_shift_drops_the_tracker_bar_line_alternatives(song):
    """After --downbeat-shift the shifts the tracker ranked (counted from its own bar lines) would be wrong."""
    path, y, sr, _ = song
    shifted = grid_for_song(path, GridOptions(downbeat_shift=1), samples=y, sr=sr)
    conf = tracking.confidence_of(shifted)
    assert conf.phase == 1.0 and conf.downbeat_shifts == ()
    assert "--downbeat-shift K" in doubt_warning(dataclass_replace(conf, meter=0.1), "song.mp3")


# --offbeat: the user's fix for a grid on the off-beats (a whole song half a beat off, which the tracker's
# own off-beat check cannot always tell: docs/beats.md, session 8)

def test_offbeat_puts_every_beat_half_way_to_the_next(song):
    """The same song with --offbeat: the same tempo, every beat on a half-way point of the default grid
    (none on its beats), and the bar lines inferred again on the new beats."""
    path, y, sr, default = song
    moved = grid_for_song(path, GridOptions(offbeat=True), samples=y, sr=sr)
    assert moved.tempo == pytest.approx(default.tempo, rel=0.01)
    mids = 0.5 * (default.times[:-1] + default.times[1:])
    assert mir_eval.beat.f_measure(mids, moved.times) > 0.97
    assert mir_eval.beat.f_measure(default.times, moved.times) < 0.05
    assert set(np.unique(moved.beat_numbers)) == {1, 2, 3, 4}
    assert tracking.confidence_of(moved) is not None   # a tracked grid, with its confidence


def test_offbeat_on_a_click_track_lands_between_the_clicks():
    """Clicks every 0.5 s: the default grid is on them, the --offbeat grid 0.25 s after each."""
    sr = 22050
    y = np.zeros(int(24 * sr), dtype=np.float32)
    click = np.exp(-np.arange(400) / 60.0) * np.sin(2 * np.pi * 1000 * np.arange(400) / sr)
    for k, start in enumerate(np.arange(0.3, 23.5, 0.5)):
        i = int(start * sr)
        y[i:i + 400] += (1.0 if k % 4 == 0 else 0.6) * click
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")   # the mids carry no chroma change at all: no log of 0 in the meter
        on = tracking.track_beats(y, sr)
        off = tracking.track_beats(y, sr, offbeat=True)
    assert np.isfinite(off.confidence.meter) and np.isfinite(off.confidence.overall)
    clicks = np.arange(0.3, 23.5, 0.5)
    assert mir_eval.beat.f_measure(clicks, on.times) > 0.95
    assert mir_eval.beat.f_measure(clicks + 0.25, off.times) > 0.95


@pytest.mark.parametrize("bad, says", [({"offbeat": True, "bpm": 120}, "without --beats and --bpm"),
                                       ({"offbeat": True, "beats": "x.beats"}, "without --beats and --bpm"),
                                       ({"offbeat": True, "tracker": "madmom"}, "for the built-in tracker")])
def test_offbeat_checks(bad, says):
    with pytest.raises(ParameterError, match=says):
        GridOptions(**bad)


def test_offbeat_on_a_dance_is_one_line_and_exit_2(tmp_path, data_dir):
    vmd = sorted((data_dir / "dances").rglob("*.vmd"))[0]
    out = tmp_path / "g.beats"
    done = subprocess.run([sys.executable, "-m", "gpchoreo", "-q", "beats", str(vmd), "-o", str(out), "--offbeat"],
                          capture_output=True, text=True)
    assert done.returncode == 2 and not out.exists()
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "--offbeat moves a song's tracked beats" in lines[0] and vmd.name in lines[0]


# The dotted check (session 8): a level whose third-points recur and whose half-way points do not may be three
# eighth notes of a beat 1.5 times as fast; it makes the level doubtful and names the 3/2, never moves it.

def _pulses(bpm, per_beat):
    """:func:`test_tempo_level._envelope` with ``per_beat`` (amplitudes of one beat's evenly spaced pulses)."""
    return _envelope(bpm, list(per_beat) * 2)


def test_a_level_divided_in_thirds_is_kept_but_names_its_three_halves():
    est = tempo.tempo_estimate(_pulses(110.0, [1.0, 0.3, 0.6]), FPS)
    assert est.bpm == pytest.approx(110.0, rel=0.02)          # kept: the check never moves the level
    assert est.thirds > tempo.THIRDS
    assert est.other_bpm == pytest.approx(165.0, rel=0.03)
    assert dotted_confidence(est.thirds, tempo.THIRDS) < LEVEL_WEAK
    conf = _conf(level=dotted_confidence(est.thirds, tempo.THIRDS), other_bpm=est.other_bpm)
    assert "try --bpm-hint 165" in doubt_warning(conf, "song.mp3").splitlines()[0]


def test_a_level_divided_in_halves_is_not_doubted_by_the_dotted_check():
    est = tempo.tempo_estimate(_pulses(110.0, [1.0, 0.5]), FPS)
    assert est.bpm == pytest.approx(110.0, rel=0.02)
    assert est.thirds is not None and est.thirds < 0           # its half-way points recur, its thirds do not
    assert dotted_confidence(est.thirds, tempo.THIRDS) == 1.0


def test_dotted_confidence_is_even_odds_at_the_threshold_and_falls_above_it():
    from gpchoreo.music.confidence import LEVEL_BAND

    t = tempo.THIRDS
    values = [dotted_confidence(t + d, t) for d in (-LEVEL_BAND / 2, -0.05, 0.0, 0.05, LEVEL_BAND / 2)]
    assert values[0] == 1.0 and values[2] == pytest.approx(LEVEL_WEAK) and values[4] == 0.0
    assert all(a > b for a, b in zip(values, values[1:]))
    assert dotted_confidence(None, t) == 1.0 == dotted_confidence(-3.0, t)
