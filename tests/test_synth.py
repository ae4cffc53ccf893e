"""Rendering new dances: bar phases, joins on the last beat, edges, pins, determinism, speed warp."""

import numpy as np
import pytest

from gpchoreo.body import quat
from gpchoreo.music.beatgrid import BeatGrid
from gpchoreo.errors import ParameterError
from gpchoreo.io.vmd import read_vmd_bytes, vmd_to_bytes
from gpchoreo.body.export import dance_to_vmd
from gpchoreo.learn.style import load_default_style
from gpchoreo.make.options import DanceOptions
from gpchoreo.make.synth import synthesize
from gpchoreo.make.timeline import plan_frames, speed_warp


@pytest.fixture(scope="module")
def style():
    return load_default_style()


def test_speed_warp_is_slow_after_and_fast_before_the_beat():
    u = np.linspace(0, 1, 1001)
    assert np.array_equal(speed_warp(u, 0.0), u)
    w = speed_warp(u, 0.6)
    v = np.gradient(w, u)
    assert w[0] == 0 and np.isclose(w[-1], 1) and np.all(np.diff(w) > 0)
    assert np.isclose(v[1], 0.4, atol=0.01) and np.isclose(v[-2], 1.6, atol=0.01)
    with pytest.raises(ParameterError):
        speed_warp(u, 1.5)


def test_plan_frames_phases_blends_and_edges():
    grid = BeatGrid.from_bpm(120, offset=1.0, meter=4, duration=10.0)   # bars of 2 s from 1 s
    times = np.arange(0, 10.5, 1 / 30)
    plan = plan_frames(grid, times)
    i = np.searchsorted(times, 1.0 - 1e-9)
    assert plan.bar[i] == 0 and plan.phase[i] == pytest.approx(0, abs=1e-6)
    mid = np.searchsorted(times, 2.0 - 1e-9)
    assert plan.phase[mid] == pytest.approx(0.5, abs=1e-6) and plan.blend[mid] == 0
    # blend ramps over the last beat only (the 4th beat of a 4/4 bar)
    in_bar0 = plan.bar == 0
    ramp = in_bar0 & (plan.blend > 0)
    assert times[ramp].min() >= 2.5 - 1e-9 and times[ramp].max() < 3.0
    assert np.all(np.diff(plan.blend[ramp]) > 0)
    # before the first downbeat: a one-beat lead-in ending at weight 1 on the downbeat
    pre = plan.bar == -1
    assert np.all(plan.blend[pre & (times < 0.5 - 1e-9)] == 0)
    assert plan.blend[pre][-1] > 0.9


def _body_quat_columns(enc):
    """Rotation columns of the pose, except the foot IK targets' (the foot lock turns a planted flat foot)."""
    return [i for i, c in enumerate(enc.columns_) if c[1] == "quat" and "足ＩＫ" not in c[0]]


def test_beat_one_of_each_bar_is_the_next_moves_own_pose(style):
    grid = BeatGrid.from_bpm(128, offset=0.5, meter=4, duration=40.0)
    from gpchoreo.make.moves import move_phase_shifts
    motion, clusters = synthesize(style, grid, 40.0, DanceOptions(seed=3, render="sharp", energy=None))
    # each move is played this far ahead (its pauses on the beats)
    shifts = move_phase_shifts(style, clusters, style.renderer("sharp"))
    enc = style.encoder()
    poses = enc.transform(motion)
    bars = grid.bars
    for k in range(1, len(clusters) - 1):
        f = int(np.ceil(bars[k, 0] * 30 - 1e-9))
        phase = (f / 30 - bars[k, 0]) / (bars[k, 1] - bars[k, 0]) + shifts[int(clusters[k])]
        want = style.renderer("sharp")(clusters[k], [phase])[0]
        qcols = _body_quat_columns(enc)
        got_q = poses[f, qcols].reshape(-1, 4)
        want_q = quat.normalize(want[qcols].reshape(-1, 4))
        assert np.degrees(quat.angle_between(got_q, want_q)).max() < 0.5


def test_beat_one_of_each_bar_is_a_member_of_its_cluster(style):
    """The default render plays real bars: on each downbeat the pose is one member's own pose."""
    grid = BeatGrid.from_bpm(128, offset=0.5, meter=4, duration=40.0)
    # the members as learned: no tempo gain, no phase shift, no energy scale (each tested on its own)
    motion, clusters = synthesize(style, grid, 40.0, DanceOptions(seed=3, amplitude=0.0, align_moves=False,
                                                                  energy=None))
    enc = style.encoder()
    poses = enc.transform(motion)
    qcols = _body_quat_columns(enc)
    render = style.member_renderer()
    played = set()
    for k in range(1, len(clusters) - 1):
        f = int(np.ceil(grid.bars[k, 0] * 30 - 1e-9))
        phase = (f / 30 - grid.bars[k, 0]) / (grid.bars[k, 1] - grid.bars[k, 0])
        got_q = poses[f, qcols].reshape(-1, 4)
        errs = {}
        for m in np.nonzero(style.member_cluster == clusters[k])[0]:
            want_q = quat.normalize(render(m, [phase])[0][qcols].reshape(-1, 4))
            errs[m] = np.degrees(quat.angle_between(got_q, want_q)).max()
        best = min(errs, key=errs.get)
        assert errs[best] < 0.5
        played.add(best)
    assert len(played) >= 0.8 * (len(clusters) - 2)      # a new bar nearly every time


def test_slow_songs_get_bigger_moves_not_faster_or_wilder_ones(style):
    from gpchoreo.make.moves import MAX_GAIN, tempo_gain
    from gpchoreo.measure.evaluate import evaluate_motion

    g = tempo_gain(np.array([40.0, 120.0, 150.0, 400.0]), 100.0, 1.0)
    np.testing.assert_allclose(g, [1 / MAX_GAIN, 1.2, 1.5, MAX_GAIN])
    assert np.all(tempo_gain(np.array([150.0]), 100.0, 0.0) == 1.0)
    # a softer rule: the square root of the tempo ratio, within [0.8, 1.25]
    g = tempo_gain(np.array([60.0, 121.0, 144.0, 400.0]), 100.0, 0.5, max_gain=1.25)
    np.testing.assert_allclose(g, [0.8, 1.1, 1.2, 1.25])
    with pytest.raises(ParameterError, match="max_gain"):
        DanceOptions(max_gain=0.9)
    grid = BeatGrid.from_bpm(90, offset=0.5, meter=4, duration=40.0)
    energy = []
    for amp in (0.0, 1.0):
        m, _ = synthesize(style, grid, 40.0, DanceOptions(seed=2, amplitude=amp, energy=None))
        energy.append(evaluate_motion(m, grid, 0, duration=40.0)["energy"])
    assert 1.05 * energy[0] < energy[1] < MAX_GAIN * energy[0]


def test_joins_are_not_rougher_than_the_moves(style):
    grid = BeatGrid.from_bpm(130, offset=1.0, meter=4, duration=60.0)
    motion, _ = synthesize(style, grid, 60.0, DanceOptions(seed=1))
    q = motion.quaternions
    ang_speed = quat.angle_between(q[1:], q[:-1]).max(axis=1) * 30   # rad/s, worst bone
    # no flips: real dances turn a bone by up to ~115 degrees in one frame (suki_yuki_maji_magic),
    # a rotation flipping through the far side of the sphere turns by ~170
    assert np.degrees(ang_speed / 30).max() < 120
    t = (np.arange(len(ang_speed)) + 0.5) / 30
    near_join = np.zeros(len(t), bool)
    for s in grid.bars[1:, 0]:
        near_join |= np.abs(t - s) < 1 / 30
    assert np.percentile(ang_speed[near_join], 99) <= 1.5 * np.percentile(ang_speed[~near_join], 99)


def test_seed_makes_identical_bytes_and_pins_hold(style):
    grid = BeatGrid.from_bpm(140, offset=0.3, meter=4, duration=30.0)
    a, ca = synthesize(style, grid, 30.0, DanceOptions(seed=7))
    b, cb = synthesize(style, grid, 30.0, DanceOptions(seed=7))
    c, cc = synthesize(style, grid, 30.0, DanceOptions(seed=8))
    va, vb = vmd_to_bytes(dance_to_vmd(a, "m")), vmd_to_bytes(dance_to_vmd(b, "m"))
    assert va == vb
    assert not np.array_equal(ca, cc) or not np.allclose(a.quaternions, c.quaternions)
    pinned, cp = synthesize(style, grid, 30.0, DanceOptions(seed=7, pins={3: 0, 4: 0, 5: 0}))
    assert list(cp[2:5]) == [0, 0, 0]


def test_output_vmd_has_every_bone_ik_on_and_feet_above_floor(style):
    grid = BeatGrid.from_bpm(120, offset=1.0, meter=3, duration=20.0)   # a waltz, first downbeat at 1 s
    motion, clusters = synthesize(style, grid, 20.0, DanceOptions(seed=0, audio_start_frame=15))
    assert motion.n_frames == 15 + 600 + 1
    vmd = read_vmd_bytes(vmd_to_bytes(dance_to_vmd(motion, "テスト")))
    assert vmd.model_name == "テスト"
    assert set(style.encoder().bone_names_) <= set(vmd.bone_names)
    ik = vmd.show_ik_keys[0].ik_states()
    assert ik["左足ＩＫ"] and ik["右足ＩＫ"]
    for name in ("左足ＩＫ", "右足ＩＫ"):
        assert motion.positions[:, motion.bone_index(name), 1].min() >= 0
    # the intro holds still until one beat (0.5 s) before the first downbeat, then the dance moves
    lead_in = 15 + 15   # VMD frame of audio time 0.5 s
    assert np.allclose(motion.quaternions[0], motion.quaternions[lead_in])
    assert not np.allclose(motion.quaternions[lead_in], motion.quaternions[lead_in + 15])


def test_a_song_shorter_than_a_bar_is_refused(style):
    grid = BeatGrid(np.array([0.0, 0.5, 1.0]), np.array([1, 2, 3]))
    with pytest.raises(ParameterError, match="shorter than one bar"):
        synthesize(style, grid, 1.2)


def test_repeated_music_repeats_the_moves_and_pins_win(style):
    grid = BeatGrid.from_bpm(128, offset=0.5, meter=4, duration=60.0)
    repeats = {j: j - 8 for j in range(16, 24)}          # bars 16..23 repeat bars 8..15
    _, free = synthesize(style, grid, 60.0, DanceOptions(seed=4))
    _, cl = synthesize(style, grid, 60.0, DanceOptions(seed=4, pins={21: 1}), repeats=repeats)
    assert cl[20] == 1
    for j, i in repeats.items():
        if j != 20:
            assert cl[j] == cl[i]
    assert not all(free[j] == free[i] for j, i in repeats.items())   # without it they differ


def test_repeated_music_repeats_families_not_bars_unless_exact(style):
    """Default: a repeated section dances the same clusters with fresh real bars (no near copies);
    ``structure="exact"`` copies the bars; ``"off"`` ignores the repeats."""
    from gpchoreo.measure.evaluate import evaluate_motion

    grid = BeatGrid.from_bpm(128, offset=0.5, meter=4, duration=60.0)
    repeats = {j: j - 12 for j in range(12, 24)}         # bars 12..23 repeat bars 0..11
    share, cl = {}, {}
    for mode in ("moves", "exact", "off"):
        motion, cl[mode] = synthesize(style, grid, 60.0, DanceOptions(seed=2, structure=mode), repeats=repeats)
        share[mode] = evaluate_motion(motion, grid, 0, duration=60.0)["near_copy_share"]
    for mode in ("moves", "exact"):
        assert all(cl[mode][j] == cl[mode][i] for j, i in repeats.items())
    assert not all(cl["off"][j] == cl["off"][i] for j, i in repeats.items())
    n = grid.n_bars
    assert share["exact"] >= 0.8 * 2 * len(repeats) / n        # sources and their copies
    assert share["moves"] <= 0.1 and share["off"] <= 0.1
    assert DanceOptions(structure=True).structure == "moves" and DanceOptions(structure=False).structure == "off"
    with pytest.raises(ParameterError, match="--structure"):
        DanceOptions(structure="copy")


def test_waltz_bars_play_four_beat_models_beat_by_beat():
    # 3/4 at 90 BPM (bars of 2 s from 1 s): with 4-beat models, song beat i plays model beat i, and
    # the next move blends in over the last beat at its own last beat, reaching its downbeat on time
    grid = BeatGrid.from_bpm(90, offset=1.0, meter=3, duration=10.0)
    times = np.arange(0, 10.5, 1 / 30)
    plan = plan_frames(grid, times, model_beats=4)
    even = plan_frames(grid, times)
    beat = 60 / 90
    for i in range(3):
        f = np.argmin(np.abs(times - (1.0 + i * beat)))
        assert plan.bar[f] == 0
        assert plan.phase[f] == pytest.approx(i / 4, abs=0.02)          # hits on the model's beats
        assert even.phase[f] == pytest.approx(i / 3, abs=0.02)          # the even spread (the paper)
    last = (plan.bar == 0) & (times >= 1.0 + 2 * beat)
    assert plan.next_phase[last][0] == pytest.approx(-0.25, abs=0.02)
    assert plan.next_phase[last][-1] == pytest.approx(0.0, abs=0.02)    # the next move's downbeat pose
    # 4/4 bars with 4-beat models: the same plan as before
    g4 = BeatGrid.from_bpm(120, offset=1.0, meter=4, duration=10.0)
    a, b = plan_frames(g4, times, model_beats=4), plan_frames(g4, times)
    assert np.array_equal(a.phase, b.phase) and a.next_phase is None
