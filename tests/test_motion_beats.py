"""Beat grid from a motion: synthetic dances with a known grid, the dance loops, non-dances."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import DATA
from gpchoreo.music import motion_beats as mb
from gpchoreo.body import quat as Q
from gpchoreo.music.beatgrid import BeatGrid
from gpchoreo.errors import NoBeatError, ParameterError
from gpchoreo.body.motion import Motion, load_motion

BONES = ["センター", "上半身", "左腕", "右腕", "首"]


def _ease(u):
    return u * u * (3 - 2 * u)


def synthetic_dance(bpm=150.0, phase=0.2, meter=4, downbeat=1, duration=40.0, fps=30.0, intro=0.0, seed=0):
    """A dance whose beats are at ``phase + k * 60 / bpm`` s and whose bars start on beat ``downbeat``.

    The body bounces down on every beat, the arms move from key to key between beats (eased, so
    they stop on every beat), and the upper body turns to a new pose that it reaches on every downbeat.
    """
    rng = np.random.default_rng(seed)
    n = int(duration * fps)
    t = np.arange(n) / fps
    period = 60.0 / bpm
    u = (t - phase) / period
    k = np.floor(u).astype(int)
    frac = u - k
    pos = np.zeros((n, len(BONES), 3))
    pos[:, 0, 1] = -0.4 * (1 + np.cos(2 * np.pi * u)) / 2  # lowest (-0.4) on the beat
    kmin = k.min()
    arm_keys = rng.uniform(-1.2, 1.2, size=(k.max() - kmin + 3, 2))
    ang = arm_keys[k - kmin] + (arm_keys[k - kmin + 1] - arm_keys[k - kmin]) * _ease(frac)[:, None]
    bar = np.floor((k - (downbeat - 1)) / meter).astype(int)
    in_bar = (k - (downbeat - 1)) % meter
    bmin = bar.min()
    body_keys = rng.uniform(-0.8, 0.8, size=bar.max() - bmin + 2)
    # the upper body turns during the last beat of each bar and lands its new pose on beat 1
    w = np.where(in_bar == meter - 1, _ease(frac), 0.0)
    body = body_keys[bar - bmin] + (body_keys[bar - bmin + 1] - body_keys[bar - bmin]) * w
    quat = np.zeros((n, len(BONES), 4))
    quat[..., 3] = 1
    quat[:, 1] = Q.from_axis_angle([0, 1, 0], body)
    quat[:, 2] = Q.from_axis_angle([0, 0, 1], ang[:, 0])
    quat[:, 3] = Q.from_axis_angle([0, 0, 1], ang[:, 1])
    still = t < intro
    pos[still] = pos[np.argmax(~still)]
    quat[still] = quat[np.argmax(~still)]
    return Motion(BONES, pos, quat, fps)


def _check_grid(grid: BeatGrid, bpm, phase, downbeat_time, fps=30.0):
    assert grid.tempo == pytest.approx(bpm, rel=0.01)
    period = 60.0 / bpm
    err = (grid.times - phase + period / 2) % period - period / 2
    assert np.max(np.abs(err)) < 1.0 / fps
    derr = (grid.downbeats - downbeat_time + 2 * period) % (4 * period) - 2 * period
    assert np.max(np.abs(derr)) < 1.0 / fps


@pytest.mark.parametrize("bpm,phase,downbeat", [(150.0, 0.2, 1), (128.0, 0.31, 3), (96.0, 0.05, 2)])
def test_synthetic_dance_grid(bpm, phase, downbeat):
    m = synthetic_dance(bpm=bpm, phase=phase, downbeat=downbeat)
    r = mb.analyze_motion(m)
    period = 60.0 / bpm
    _check_grid(r.grid, bpm, phase, phase + (downbeat - 1) * period)
    assert r.grid.meter == 4
    assert 0 <= r.grid.times[0] < period + 1e-9
    assert r.grid.times[-1] <= m.duration


@pytest.mark.parametrize("bpm", [131.3, 97.7, 150.2])
def test_non_round_tempo_is_kept(bpm):
    """The round-tempo prior only wins when the pauses fit it as well: a steady dance at a tempo
    0.2-0.3 BPM off a round one keeps its own (over 40 s that would drift 2-3 frames)."""
    r = mb.analyze_motion(synthetic_dance(bpm=bpm, phase=0.2))
    assert r.tempo == pytest.approx(bpm, abs=0.02)


def test_round_tempo_is_exact():
    r = mb.analyze_motion(synthetic_dance(bpm=128.0, phase=0.31))
    assert r.tempo == pytest.approx(128.0, abs=1e-9)


def test_intro_is_skipped_and_grid_extrapolated():
    m = synthetic_dance(bpm=140.0, phase=0.1, intro=8.0)
    r = mb.analyze_motion(m)
    assert r.active[0] == pytest.approx(8.0, abs=1.0)
    assert r.grid.times[0] < 60 / 140  # the grid covers the still intro too
    _check_grid(r.grid, 140.0, 0.1, 0.1)


def test_known_bpm_and_meter3():
    m = synthetic_dance(bpm=120.0, phase=0.4, meter=3, downbeat=2)
    g = mb.grid_from_motion(m, meter=3, bpm=120.0)
    assert g.meter == 3
    assert g.tempo == pytest.approx(120.0, rel=0.005)
    period = 0.5
    derr = (g.downbeats - (0.4 + period) + 1.5 * period) % (3 * period) - 1.5 * period
    assert np.max(np.abs(derr)) < 1 / 30


def test_motion_speed_shape_and_units():
    m = synthetic_dance(duration=5.0)
    speed, fps = mb.motion_speed(m)
    assert speed.shape == (m.n_frames,) and fps == 30.0
    assert np.all(speed >= 0) and speed.max() > 1.0
    still = Motion.rest(BONES, 50)
    assert np.allclose(mb.motion_speed(still)[0], 0.0)


def test_still_and_short_motions():
    with pytest.raises(NoBeatError, match="no steady beat"):
        mb.grid_from_motion(Motion.rest(BONES, 600), name="still.vmd")
    with pytest.raises(NoBeatError, match="no steady beat found in short"):
        mb.grid_from_motion(synthetic_dance(duration=3.0), name="short")
    with pytest.raises(ParameterError):
        mb.grid_from_motion(synthetic_dance(duration=10.0), bpm_range=(200, 70))
    with pytest.raises(ParameterError):
        mb.grid_from_motion(synthetic_dance(duration=10.0), meter=0)


@pytest.mark.parametrize("name", ["Realistic Standing.vmd", "good_mood_loop_140f_no_movement.vmd",
                                  "waiting_465f.vmd"])
def test_non_dances_have_no_beat(name):
    with pytest.raises(NoBeatError, match="no steady beat found in"):
        mb.grid_from_motion(load_motion(DATA / "non_dance" / name), name=name)


def _tiled_loop(path, reps=8, length=60):
    m = load_motion(path)
    pos = np.concatenate([np.tile(m.positions[:length], (reps, 1, 1)), m.positions[:1]])
    qua = np.concatenate([np.tile(m.quaternions[:length], (reps, 1, 1)), m.quaternions[:1]])
    return Motion(m.bone_names, pos, qua, m.fps)


def test_dance_loops_tempo_and_beats():
    """120 BPM loops of one bar (60 frames): tempo within 1 %, beats on multiples of 15 frames.

    The downbeat is not asserted: most loops mirror left/right every two beats (see the benchmark).
    """
    loops = sorted((DATA / "dances" / "dance_loops").glob("*.vmd"))
    assert len(loops) == 7
    on_beat = 0
    for f in loops:
        r = mb.analyze_motion(_tiled_loop(f), min_confidence=0.0)
        assert r.tempo == pytest.approx(120.0, rel=0.01), f.name
        err = (r.grid.times * 30 + 7.5) % 15 - 7.5
        on_beat += np.max(np.abs(err)) < 1.5
    assert on_beat >= 6


def test_wavefile_tempo():
    m = load_motion(DATA / "dances" / "wavefile" / "wavefile_v2.vmd")
    r = mb.analyze_motion(m, name="wavefile_v2.vmd")
    # the song's tempo from its audio beats (benchmarks/motion_beats.py): 135.0 BPM (madmom's downbeats
    # on a line), 135.2 (gpchoreo's tracker); the periodogram alone said 135.4, the round-tempo prior 135.0
    assert r.tempo == pytest.approx(135.0, abs=0.05)
    assert 4.0 < r.active[0] < 8.0


def test_wavefile_bar_phase_matches_madmom_downbeats():
    """The motion's bar lines sit on the song's downbeats as madmom tracks them.

    Reference (benchmarks/motion_beats.py, madmom's RNN+DBN downbeats of wavefile_short.mp3, +155
    frames): downbeats on a line 6.0800 s + k * 1.77778 s (135.00 BPM, max residual 19 ms). The
    motion's tempo comes out 0.3 % fast (135.4 BPM: the dancer's bounce moves from the off-beat in
    the first 30 s to about 3 frames after the beat later, and a constant-tempo fit reads that as
    a faster tempo), so its bar lines drift from 8 frames late to on time over the dance. Every
    bar must still start within 9 frames (less than a beat) of a madmom downbeat: the bar phase is right.
    """
    m = load_motion(DATA / "dances" / "wavefile" / "wavefile_v2.vmd")
    r = mb.analyze_motion(m, name="wavefile_v2.vmd")
    db = r.grid.downbeats[(r.grid.downbeats > 6.0) & (r.grid.downbeats < 87.0)]
    bar = 1.77778391
    err = (db - (6.24662745 - 5 / 30) + bar / 2) % bar - bar / 2
    assert np.mean(np.abs(err) <= 9 / 30) >= 0.95


def test_error_names_the_file_else_the_model():
    still = Motion.rest(BONES, 600, model_name="ぜかまし")
    with pytest.raises(NoBeatError, match=r"no steady beat found in dances/x\.vmd"):
        mb.grid_from_motion(still, name="dances/x.vmd")
    with pytest.raises(NoBeatError, match=r"the motion \(made for model 'ぜかまし'\)"):
        mb.grid_from_motion(still)


def test_dance_loops_beats_within_a_frame():
    """The loops' beats are on frames 0, 15, 30, 45 (corpus.toml): the motion grid's median offset
    is within one frame on 6 of the 7 loops and over all of them (04 lands on the off-beats)."""
    loops = sorted((DATA / "dances" / "dance_loops").glob("*.vmd"))
    med = []
    for f in loops:
        r = mb.analyze_motion(_tiled_loop(f), min_confidence=0.0)
        med.append(np.median((r.grid.times * 30 + 7.5) % 15 - 7.5))
    med = np.array(med)
    assert np.sum(np.abs(med) <= 1) >= 6, med
    assert abs(np.median(med)) <= 1


def test_dance_loops_downbeats():
    """Each loop is one bar from a downbeat (corpus.toml), tiled: no bar differs from the next, so
    the novelty and hit scores have no evidence beyond one bar, and beat 1 goes where the movement
    starts. Before that prior 1 of 7 loops had its downbeat right (5 are mirror images at half a bar)."""
    loops = sorted((DATA / "dances" / "dance_loops").glob("*.vmd"))
    on_bar = within_frame = 0
    for f in loops:
        r = mb.analyze_motion(_tiled_loop(f), min_confidence=0.0)
        err = (r.grid.downbeats * 30 + 30) % 60 - 30
        on_bar += np.all(np.abs(err) < 7.5)  # beat 1 on the bar line's beat (not beat 2, 3 or 4)
        within_frame += np.all(np.abs(err) <= 1)
    assert on_bar == 7
    assert within_frame >= 6  # loop 04's beats sit 2.1 frames late


def test_onset_prior_does_not_override_clear_scores():
    """A dance cut mid-bar that moves from its first frame: its downbeat comes from the scores."""
    m = synthetic_dance(bpm=120.0, phase=0.4, meter=3, downbeat=2)
    r = mb.analyze_motion(m, meter=3)
    assert not r.downbeat_from_start


def test_movement_onset():
    speed = np.r_[np.zeros(10), np.full(5, 0.5), np.full(20, 3.0)]
    assert mb.movement_onset(speed) == 15
    assert mb.movement_onset(np.zeros(5)) == 0


def _wavefile_offsets(wf):
    """Frames from each motion-grid beat (inside the dancing span) to the nearest madmom beat of its song."""
    from gpchoreo.music.beatgrid import read_grid
    m = load_motion(DATA / "dances" / "wavefile" / wf)
    r = mb.analyze_motion(m, name=wf)
    song = read_grid(DATA / "reference_beats" / "songs__wavefile_short.beats").times + 155 / 30
    g = r.grid.times[(r.grid.times > r.active[0]) & (r.grid.times < r.active[1])]
    j = np.clip(np.searchsorted(song, g), 1, song.size - 1)
    return np.where(np.abs(g - song[j - 1]) < np.abs(g - song[j]), g - song[j - 1], g - song[j]) * 30


@pytest.mark.parametrize("wf", ["wavefile_v2.vmd", "wavefile_lat.vmd"])
def test_wavefile_motion_grid_does_not_drift(wf):
    """At the round tempo the grid keeps one phase against the song: the beats' offsets to madmom's
    beats spread by well under a frame (p10-p90; at 135.4 BPM they drifted from -3 to +6 frames),
    and their median is within 1.5 frames (+1.3/+1.4; +2.5 before)."""
    d = _wavefile_offsets(wf)
    assert np.percentile(d, 90) - np.percentile(d, 10) < 0.5
    assert abs(np.median(d)) <= 1.5


@pytest.mark.parametrize("wf", ["wavefile_v2.vmd", "wavefile_lat.vmd"])
def test_wavefile_motion_grid_on_the_dances_own_hits(wf):
    """By the Beat Align Score's own lag (the whole-frame shift of the beats that best meets the
    dance's kinematic beats), the motion grid is within a frame of the dance's hits; so are madmom's
    beats of the song at offset 155 (+1: the dance hits a frame after them, which is why the grid
    is +1.3/+1.4 frames against madmom above). The grid put 2.5 frames off, as before the fix, is
    2 or more frames off by the same measure: the test can fail."""
    from gpchoreo.measure.beat_metrics import beat_lag, kinematic_beats

    m = load_motion(DATA / "dances" / "wavefile" / wf)
    r = mb.analyze_motion(m, name=wf)
    kin = kinematic_beats(mb.world_joints(m), 30.0)
    g = r.grid.times[(r.grid.times > r.active[0]) & (r.grid.times < r.active[1])]
    assert abs(beat_lag(g, kin, 30.0)[0]) <= 1
    assert abs(beat_lag(g + 2.5 / 30, kin, 30.0)[0]) >= 2
    assert abs(beat_lag(g - 2.5 / 30, kin, 30.0)[0]) >= 2
