"""Metrics on synthetic motions with known answers."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from gpchoreo.measure import beat_metrics, motion_metrics, variety
from gpchoreo.errors import NoBeatError, ParameterError


def beat_motion(period=0.5, offset=0.0, fps=60.0, duration=6.0, n_joints=3, seed=0):
    """Joints swinging as A cos(pi (t - offset) / period): speed zero exactly at offset + k period."""
    t = np.arange(int(round(duration * fps))) / fps
    rng = np.random.default_rng(seed)
    amp = rng.uniform(1, 3, size=(n_joints, 3))
    phase = np.cos(np.pi * (t - offset) / period)
    return phase[:, None, None] * amp[None], t


# ----------------------------------------------------------------------------- beats

def test_kinematic_beats_sit_on_speed_zeros():
    pos, t = beat_motion(period=0.5, offset=0.1, fps=60.0)
    kb = beat_metrics.kinematic_beats(pos, 60.0)
    kb = kb[(kb > 0.3) & (kb < 5.7)]  # smoothing shifts minima near the ends
    expect = 0.1 + 0.5 * np.arange(1, 12)
    assert kb.size == expect.size
    np.testing.assert_allclose(kb, expect, atol=1e-9)


def test_kinematic_beats_refine_subframe():
    # beats at non-frame-aligned times: refinement lands within a fraction of a frame
    fps = 30.0
    pos, t = beat_motion(period=0.4, offset=0.013, fps=fps, duration=4.0)
    kb = beat_metrics.kinematic_beats(pos, fps, refine=True)
    kb = kb[(kb > 0.2) & (kb < 3.8)]
    expect = 0.013 + 0.4 * np.arange(1, 10)
    assert kb.size == expect.size
    np.testing.assert_allclose(kb, expect, atol=0.25 / fps)


def test_kinematic_beats_still_motion_has_none():
    pos = np.ones((100, 4, 3))
    assert beat_metrics.kinematic_beats(pos, 30.0).size == 0


def test_held_pose_counts_once():
    # move, hold for 10 frames, move back: one beat at the middle of the hold
    fps = 30.0
    x = np.concatenate([np.linspace(0, 1, 20), np.ones(10), np.linspace(1, 0, 20)[1:]])
    pos = np.zeros((x.size, 1, 3))
    pos[:, 0, 0] = x
    kb = beat_metrics.kinematic_beats(pos, fps, sigma_frames=0)
    assert kb.size == 1
    # hold spans frames 19..29 -> zero-speed samples 19..28, centre 23.5 -> time 24/30
    assert kb[0] == pytest.approx(24 / fps)


def test_beat_align_aligned_and_shifted():
    pos, t = beat_motion(period=0.5, fps=60.0)
    kb = beat_metrics.kinematic_beats(pos, 60.0)
    music = 0.5 * np.arange(1, 12)
    assert beat_metrics.beat_align_score(music, kb) == pytest.approx(1.0, abs=1e-9)
    assert beat_metrics.beat_align_score_fact(music, kb) == pytest.approx(1.0, abs=1e-9)
    # shifting the music by sigma gives exp(-1/2) for every beat
    assert beat_metrics.beat_align_score(music + 0.05, kb) == pytest.approx(np.exp(-0.5), abs=1e-9)
    # by 2 sigma: exp(-2)
    assert beat_metrics.beat_align_score(music + 0.1, kb, sigma=0.05) == pytest.approx(np.exp(-2), abs=1e-9)


def test_beat_align_variants_differ():
    # twice as many kinematic beats as music beats: half of the kinematic beats sit off-beat
    kb = np.arange(1, 21) * 0.25
    music = np.arange(1, 11) * 0.5
    assert beat_metrics.beat_align_score(music, kb) == pytest.approx(1.0)
    off = np.exp(-0.25 ** 2 / (2 * 0.05 ** 2))
    assert beat_metrics.beat_align_score_fact(music, kb) == pytest.approx((1 + off) / 2)


def test_beat_align_edge_cases():
    with pytest.raises(NoBeatError, match="music beats"):
        beat_metrics.beat_align_score([], [1.0])
    assert beat_metrics.beat_align_score([1.0, 2.0], []) == 0.0
    with pytest.raises(NoBeatError, match="kinematic beats"):
        beat_metrics.beat_align_score_fact([1.0], [])
    with pytest.raises(ParameterError):
        beat_metrics.beat_align_score([1.0], [1.0], sigma=0)
    with pytest.raises(ParameterError):
        beat_metrics.beat_align_score([np.nan], [1.0])


def test_reference_constant():
    assert beat_metrics.AISTPP_GT_BEAT_ALIGN == 0.2374


# ----------------------------------------------------------------------------- smoothness

def test_join_smoothness_spikes_at_boundaries():
    fps = 30.0
    n = 240
    t = np.arange(n) / fps
    pos = np.zeros((n, 2, 3))
    pos[:, :, 0] = np.sin(2 * np.pi * 0.7 * t + 0.3)[:, None]
    bounds = np.array([2.0, 4.0, 6.0])
    # a jump of 0.5 units at each boundary frame: a bad join
    for b in bounds:
        pos[int(round(b * fps)):, :, 1] += 0.5
    r = motion_metrics.join_smoothness(pos, fps, bounds)
    assert r["accel_ratio_p50"] > 20
    assert r["jerk_ratio_p50"] > 20
    assert r["n_boundary_frames"] == 9
    # the smooth motion without jumps: boundary frames look like the others
    pos[:, :, 1] = 0
    r2 = motion_metrics.join_smoothness(pos, fps, bounds)
    assert 0.2 < r2["accel_ratio_p50"] < 5
    assert r2["accel_boundary_p99"] < r["accel_boundary_p99"] / 10


def test_join_smoothness_constant_acceleration_and_still():
    fps = 30.0
    t = np.arange(90) / fps
    pos = np.zeros((90, 1, 3))
    pos[:, 0, 0] = 0.5 * 4.0 * t ** 2  # a = 4 units/s^2 everywhere, jerk 0
    r = motion_metrics.join_smoothness(pos, fps, [1.0, 2.0])
    assert r["accel_boundary_p50"] == pytest.approx(4.0)
    assert r["accel_inside_p99"] == pytest.approx(4.0)
    assert r["accel_ratio_p95"] == pytest.approx(1.0)
    assert r["jerk_inside_p99"] == pytest.approx(0.0, abs=1e-6)
    still = motion_metrics.join_smoothness(np.zeros((90, 2, 3)), fps, [1.0])
    assert still["accel_ratio_p50"] == 1.0 and still["jerk_ratio_p99"] == 1.0
    with pytest.raises(ParameterError, match="inside the motion"):
        motion_metrics.join_smoothness(pos, fps, [10.0])


# ----------------------------------------------------------------------------- feet

def test_foot_slides_at_known_speed():
    fps = 30.0
    n = 90
    t = np.arange(n) / fps
    pos = np.zeros((n, 3, 3))
    pos[:, 0, 0] = 3.0 * t        # planted foot (y = 0) sliding at 3 units/s along X
    pos[:, 0, 2] = 4.0 * t        # ... and 4 along Z: 5 units/s horizontally
    pos[:, 1, 1] = 5.0            # the other foot lifted high: never planted
    pos[:, 2, 1] = 10.0           # hip
    r = motion_metrics.foot_contact(pos, fps, [0, 1])
    assert r["slide_speed_mean"] == pytest.approx(5.0)
    assert r["slide_speed_p95"] == pytest.approx(5.0)
    assert r["planted_share"] == pytest.approx(0.5)
    assert r["below_floor_share"] == 0.0


def test_foot_below_floor_share():
    fps = 30.0
    n = 100
    pos = np.zeros((n, 2, 3))
    pos[:, 0, 1] = 1.0            # ankle standing 1 unit above the floor
    pos[:, 1, 1] = 0.0
    pos[10:35, 1, 1] = -0.5       # toe 0.5 under the floor on 25 % of frames
    r = motion_metrics.foot_contact(pos, fps, [[0, 1]], foot_heights=[1.0, 0.0])
    assert r["below_floor_share"] == pytest.approx(0.25)
    assert r["max_penetration"] == pytest.approx(0.5)
    # without the ankle's standing height the ankle is "floating", not below: same answer
    r2 = motion_metrics.foot_contact(pos, fps, [1])
    assert r2["below_floor_share"] == pytest.approx(0.25)
    # floor raised to 0.6: the ankle (at 1.0, standing height 1.0) is now 0.6 under it
    r3 = motion_metrics.foot_contact(pos, fps, [0], floor_y=0.6, foot_heights=[1.0])
    assert r3["below_floor_share"] == 1.0


def test_pfc_zero_when_a_foot_is_static_and_positive_when_skating():
    fps = 30.0
    n = 120
    t = np.arange(n) / fps
    pos = np.zeros((n, 3, 3))
    pos[:, 2, 1] = 10 + np.sin(2 * np.pi * t)  # hip bobbing: accelerates up and down
    pos[:, 1, 0] = np.sin(3 * t)               # right foot moving, left foot static
    r = motion_metrics.foot_contact(pos, fps, [0, 1], hip_index=2)
    assert r["pfc"] == pytest.approx(0.0, abs=1e-12)
    pos[:, 0, 0] = 2.0 * t                     # now the left foot skates at 2 units/s
    r = motion_metrics.foot_contact(pos, fps, [0, 1], hip_index=2)
    assert r["pfc"] > 0.1
    # a hip that never accelerates needs no support
    pos[:, 2, 1] = 10
    assert motion_metrics.foot_contact(pos, fps, [0, 1], hip_index=2)["pfc"] == 0.0
    with pytest.raises(ParameterError, match="two feet"):
        motion_metrics.foot_contact(pos, fps, [0], hip_index=2)
    with pytest.raises(ParameterError, match="out of range"):
        motion_metrics.foot_contact(pos, fps, [0, 7])


# ----------------------------------------------------------------------------- energy, diversity

def test_motion_energy_and_diversity():
    fps = 30.0
    t = np.arange(60) / fps
    pos = np.zeros((60, 2, 3))
    pos[:, 0, 0] = 2.0 * t
    pos[:, 1, 2] = -4.0 * t
    assert motion_metrics.motion_energy(pos, fps) == pytest.approx(3.0)
    assert motion_metrics.motion_energy(np.zeros((10, 2, 3)), fps) == 0.0
    feats = np.array([[0.0, 0.0], [3.0, 4.0], [0.0, 0.0]])
    assert variety.diversity(feats) == pytest.approx((5 + 0 + 5) / 3)
    with pytest.raises(ParameterError, match="at least 2"):
        variety.diversity(feats[:1])
    assert variety.distinct_count([3, 1, 3, 2, 1]) == 3


# ----------------------------------------------------------------------------- Fréchet

def _frechet_scipy(a, b):
    mu_a, mu_b = a.mean(0), b.mean(0)
    sa, sb = np.atleast_2d(np.cov(a, rowvar=False)), np.atleast_2d(np.cov(b, rowvar=False))
    covmean = scipy.linalg.sqrtm(sa @ sb).real
    return np.sum((mu_a - mu_b) ** 2) + np.trace(sa + sb - 2 * covmean)


def test_frechet_matches_scipy_sqrtm():
    rng = np.random.default_rng(3)
    for d in (1, 4, 9):
        la = rng.normal(size=(d, d))
        a = rng.normal(size=(200, d)) @ la + rng.normal(size=d)
        b = rng.normal(size=(150, d)) @ rng.normal(size=(d, d)) + rng.normal(size=d)
        assert variety.frechet_distance(a, b) == pytest.approx(_frechet_scipy(a, b), rel=1e-6, abs=1e-9)
    assert variety.frechet_distance(a, a) == pytest.approx(0.0, abs=1e-8)


def test_frechet_diagonal_closed_form():
    rng = np.random.default_rng(4)
    mu_a, mu_b = rng.normal(size=5), rng.normal(size=5)
    va, vb = rng.uniform(0.1, 3, 5), rng.uniform(0.1, 3, 5)
    exact = np.sum((mu_a - mu_b) ** 2) + np.sum((np.sqrt(va) - np.sqrt(vb)) ** 2)
    assert variety.frechet_gaussians(mu_a, np.diag(va), mu_b, np.diag(vb)) == pytest.approx(exact, rel=1e-10)
    # sample estimate converges to the closed form
    a = mu_a + rng.normal(size=(40000, 5)) * np.sqrt(va)
    b = mu_b + rng.normal(size=(40000, 5)) * np.sqrt(vb)
    assert variety.frechet_distance(a, b) == pytest.approx(exact, rel=0.05)


def test_frechet_errors_and_standardize():
    rng = np.random.default_rng(5)
    a = rng.normal(size=(30, 3))
    with pytest.raises(ParameterError, match="at least 2"):
        variety.frechet_distance(a[:1], a)
    with pytest.raises(ParameterError):
        variety.frechet_distance(a, a[:, :2])
    # standardising makes the distance independent of feature units
    b = rng.normal(size=(30, 3)) + 1
    scale = np.array([1.0, 100.0, 0.01])
    assert variety.frechet_distance(a * scale, b * scale, standardize=True) == pytest.approx(
        variety.frechet_distance(a, b, standardize=True))


def test_kinetic_bar_features_known_values():
    fps = 30.0
    n = 120
    t = np.arange(n) / fps
    pos = np.zeros((n, 2, 3))
    pos[:, 0, 0] = 2.0 * t                   # joint 0: 2 units/s horizontally
    pos[:, 1, 1] = 3.0 * t                   # joint 1: 3 units/s vertically
    bars = np.array([[0.0, 2.0], [2.0, 4.0]])
    f = variety.kinetic_bar_features(pos, fps, bars)
    assert f.shape == (2, 3 * 2 + 2)
    np.testing.assert_allclose(f[:, 0], 2.0)          # hor energy joint 0 = 0.5 * 2^2
    np.testing.assert_allclose(f[:, 1], 0.0)
    np.testing.assert_allclose(f[:, 2], 0.0)
    np.testing.assert_allclose(f[:, 3], 4.5)          # ver energy joint 1 = 0.5 * 3^2
    np.testing.assert_allclose(f[:, 4:6], 0.0, atol=1e-9)
    np.testing.assert_allclose(f[:, 6], 2.5)          # mean speed
    with pytest.raises(ParameterError, match="bar 0"):
        variety.kinetic_bar_features(pos, fps, [[10.0, 12.0]])


def test_bad_positions():
    with pytest.raises(ParameterError, match="shape"):
        motion_metrics.motion_energy(np.zeros((10, 3)), 30.0)
    bad = np.zeros((10, 2, 3))
    bad[3, 1, 0] = np.nan
    with pytest.raises(ParameterError, match="NaN"):
        beat_metrics.kinematic_beats(bad, 30.0)
    with pytest.raises(ParameterError, match="fps"):
        motion_metrics.motion_energy(np.zeros((10, 2, 3)), 0.0)


# ----------------------------------------------------------------------------- variety between bars

def _bars_motion(patterns, fps=30.0, frames_per_bar=60, shifts=None):
    """Concatenate per-bar joint patterns (frames_per_bar, J, 3), each shifted by shifts[k] (3,)."""
    parts = []
    for k, pat in enumerate(patterns):
        parts.append(pat + (0 if shifts is None else np.asarray(shifts[k])))
    pos = np.concatenate(parts)
    bars = np.array([[k * frames_per_bar, (k + 1) * frames_per_bar] for k in range(len(patterns))]) / fps
    return pos, bars


def test_near_copies_see_through_a_step_aside_but_not_a_change_of_move():
    t = np.arange(60) / 60
    move = np.stack([np.stack([np.sin(2 * np.pi * t) * (j + 1), np.cos(2 * np.pi * t), 0 * t], -1)
                     for j in range(4)], 1)                                   # (60, 4, 3)
    other = move[:, :, [1, 0, 2]] * 1.5
    pos, bars = _bars_motion([move, move, other, move], shifts=[[0, 0, 0], [3, 0, 2], [0, 0, 0], [-1, 0, 0]])
    traj = variety.bar_trajectories(pos, 30.0, bars, hip_index=0)
    assert variety.near_copy_share(traj) == pytest.approx(0.75)                     # bars 0, 1, 3 are one move
    absolute = variety.bar_trajectories(pos, 30.0, bars, hip_index=None)
    assert variety.near_copy_share(absolute) < 0.75                                 # without the hip reference, a step aside counts
    # the RMS distance is scipy's Euclidean distance over the flattened trajectories / sqrt(size)
    from scipy.spatial.distance import pdist, squareform
    flat = traj.reshape(len(traj), -1)
    np.testing.assert_allclose(variety.bar_distances(traj), squareform(pdist(flat)) / np.sqrt(flat.shape[1]), atol=1e-6)


def test_pose_variety_of_a_vertical_offset_is_its_rms():
    rng = np.random.default_rng(0)
    base = rng.normal(size=(60, 5, 3))
    pos, bars = _bars_motion([base, base], shifts=[[0, 0, 0], [0, 0.9, 0]])
    traj = variety.bar_trajectories(pos, 30.0, bars, hip_index=0)
    assert variety.pose_variety(traj) == pytest.approx(0.9 / np.sqrt(3), rel=1e-6)   # only y differs: RMS over x, y, z
    with pytest.raises(ParameterError):
        variety.pose_variety(traj[:1])


def test_kinetic_variety_of_two_constant_speeds():
    fps = 30.0
    n = 60
    t = np.arange(2 * n) / fps
    pos = np.zeros((2 * n, 2, 3))
    # joint 0 moves at 1 unit/s in bar 0 and 3 units/s in bar 1; joint 1 stands still throughout
    pos[:n + 1, 0, 0] = t[:n + 1]
    pos[n:, 0, 0] = t[n] + 3 * (t[n:] - t[n])
    bars = np.array([[0, n], [n, 2 * n - 1]]) / fps
    # per-joint mean speeds: (1, 0) and (3, 0); RMS over the 2 joints of the difference = 2 / sqrt(2)
    assert variety.kinetic_variety(pos, fps, bars) == pytest.approx(2 / np.sqrt(2), rel=1e-6)


# ----------------------------------------------------------------------------- beat lag

def _brute_force_lag(music, kin, fps, period, sigma=0.05):
    """Independent reference: score every shift with a full distance matrix, keep the best."""
    half = int(np.floor(period * fps / 2 + 1e-9))
    best = None
    for s in sorted(range(-half, half + 1), key=lambda s: (abs(s), s)):
        d = np.abs((music + s / fps)[:, None] - kin[None, :]).min(axis=1)
        sc = float(np.mean(np.exp(-d ** 2 / (2 * sigma ** 2))))
        if best is None or sc > best[1]:
            best = (s, sc)
    return best


@pytest.mark.parametrize("true_lag", [-6, -3, -1, 0, 2, 5])
def test_beat_lag_finds_a_known_shift_with_its_sign(true_lag):
    # kinematic beats `true_lag` frames after each music beat (negative: before), plus jitter and
    # a few spurious pauses; the lag must come back with its sign: < 0 = the dance is early
    rng = np.random.default_rng(3)
    fps, period = 30.0, 0.5
    music = 1.0 + period * np.arange(40)
    kin = music + true_lag / fps + rng.normal(0, 0.2 / fps, music.size)
    kin = np.sort(np.concatenate([kin, rng.uniform(1, 20, 8)]))
    lag, best = beat_metrics.beat_lag(music, kin, fps)
    assert lag == true_lag
    assert best == pytest.approx(beat_metrics.beat_align_score(music + lag / fps, kin))
    assert best >= beat_metrics.beat_align_score(music, kin)
    assert (lag, best) == pytest.approx(_brute_force_lag(music, kin, fps, period))


def test_beat_lag_matches_brute_force_on_random_beats():
    rng = np.random.default_rng(0)
    for _ in range(20):
        period = rng.uniform(0.3, 0.9)
        music = np.cumsum(rng.normal(period, 0.01, 30))
        kin = np.sort(rng.uniform(music[0] - 1, music[-1] + 1, rng.integers(5, 80)))
        lag, best = beat_metrics.beat_lag(music, kin, 30.0, period=period)
        ref_lag, ref_best = _brute_force_lag(music, kin, 30.0, period)
        assert best == pytest.approx(ref_best, abs=1e-12)
        assert lag == ref_lag


def test_beat_lag_searches_only_half_a_beat_and_handles_empty():
    music = 0.5 * np.arange(1, 21)
    # hits 10 frames late at 120 BPM (15 frames a beat) are 5 frames early of the next beat
    lag, _ = beat_metrics.beat_lag(music, music + 10 / 30, 30.0)
    assert lag == -5
    assert beat_metrics.beat_lag(music, np.zeros(0), 30.0) == (0, 0.0)
    with pytest.raises(NoBeatError):
        beat_metrics.beat_lag(np.zeros(0), music, 30.0)
    with pytest.raises(NoBeatError):
        beat_metrics.beat_lag([1.0], music, 30.0)
    with pytest.raises(ParameterError):
        beat_metrics.beat_lag(music, music, 0.0)
