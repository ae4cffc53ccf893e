"""Sampling VMD keys into a dense Motion: Bezier curves, MMD's key/curve convention, holds, slerp."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from conftest import require_data
from gpchoreo.body import quat as Q
from gpchoreo.io.bezier import bezier_progress, curves_from_interpolation
from gpchoreo.io.vmd import LINEAR_INTERPOLATION, VmdMotion, make_bone_keys, motion_to_vmd, read_vmd
from gpchoreo.body.motion import load_motion, sample_vmd

WAVEFILE = require_data() / "dances" / "wavefile" / "wavefile_v2.vmd"


def block(x=(20, 20, 107, 107), y=(20, 20, 107, 107), z=(20, 20, 107, 107), r=(20, 20, 107, 107),
          mmd_physics_bytes=True):
    """A 64-byte block as MMD writes it; each curve given as (x1, y1, x2, y2)."""
    curves = np.array([x, y, z, r], dtype=np.uint8)            # (curve, param)
    row0 = curves.T.reshape(16)                                  # param-major
    rows = np.zeros((4, 16), np.uint8)
    for i in range(4):
        rows[i, :16 - i] = row0[i:]
    if mmd_physics_bytes:
        rows[0, 2:4] = 0                                         # MMD's physics switch bytes
    return rows.reshape(64)


def reference_progress(t, x1, y1, x2, y2):
    """Independent scalar solver (scipy brentq) for one curve."""
    bx = lambda s, a, b: 3 * a * s * (1 - s) ** 2 + 3 * b * s ** 2 * (1 - s) + s ** 3
    if t <= 0 or t >= 1:
        return float(t)
    s = brentq(lambda s: bx(s, x1, x2) - t, 0.0, 1.0, xtol=1e-14)
    return bx(s, y1, y2)


def test_linear_curve_is_exactly_t():
    t = np.linspace(0, 1, 1001)
    a, b = 20 / 127, 107 / 127
    assert np.array_equal(bezier_progress(t, a, a, b, b), t)
    assert np.array_equal(bezier_progress(t, 0.0, 0.0, 1.0, 1.0), t)


def test_hand_computed_curve():
    # x1 = 0, x2 = 1: x(s) = 3s^2 - 2s^3; y1 = y2 = 0: y(s) = s^3
    s = np.array([0.25, 0.5, 0.8])
    t = 3 * s ** 2 - 2 * s ** 3
    np.testing.assert_allclose(bezier_progress(t, 0.0, 0.0, 1.0, 0.0), s ** 3, atol=1e-12)
    assert bezier_progress(0.5, 0, 0, 1, 0) == pytest.approx(0.125, abs=1e-12)


@pytest.mark.parametrize("handles", [(0, 127, 127, 0), (127, 0, 0, 127), (0, 0, 0, 127), (127, 127, 127, 0),
                                     (127, 0, 127, 0), (0, 127, 0, 127), (64, 20, 64, 107), (1, 126, 126, 1)])
def test_extreme_handles_against_brentq(handles):
    x1, y1, x2, y2 = (h / 127 for h in handles)
    t = np.concatenate([np.linspace(0, 1, 57), [1e-9, 1 - 1e-9, 1e-4]])
    got = bezier_progress(t, x1, y1, x2, y2)
    want = np.array([reference_progress(v, x1, y1, x2, y2) for v in t])
    np.testing.assert_allclose(got, want, atol=1e-9)


def test_curves_from_interpolation_reads_mmd_layout():
    b = block(x=(10, 20, 30, 40), y=(50, 60, 70, 80), z=(90, 100, 110, 120), r=(1, 2, 3, 4))
    c = curves_from_interpolation(b[None]) * 127
    np.testing.assert_allclose(c[0], [[10, 20, 30, 40], [50, 60, 70, 80], [90, 100, 110, 120], [1, 2, 3, 4]])
    b2 = block(x=(10, 20, 30, 40), z=(90, 100, 110, 120), mmd_physics_bytes=False)
    np.testing.assert_allclose(curves_from_interpolation(b2[None])[0, 2] * 127, [90, 100, 110, 120])
    # a writer that fills only row 0: read row 0 as it is
    b3 = b2.copy()
    b3[16:] = 0
    np.testing.assert_allclose(curves_from_interpolation(b3[None])[0, 2] * 127, [90, 100, 110, 120])


def _vmd(name_frames_pos_quat_interp):
    rows = name_frames_pos_quat_interp
    keys = make_bone_keys([r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows],
                          [r[3] for r in rows], np.array([r[4] for r in rows]))
    return VmdMotion(bone_keys=keys)


I = [0, 0, 0, 1]
LIN = LINEAR_INTERPOLATION


def test_curve_of_the_later_key_shapes_the_segment():
    ease = block(x=(127, 0, 127, 0))   # x1=1,y1=0,x2=1,y2=0: slow start
    q10 = Q.from_axis_angle([0, 1, 0], np.pi / 2)
    # curve in the LATER key: used
    m = sample_vmd(_vmd([("センター", 0, [0, 0, 0], I, LIN), ("センター", 10, [10, 0, 0], q10, ease)]))
    t = np.arange(11) / 10
    want = np.array([reference_progress(v, 1, 0, 1, 0) for v in t]) * 10
    np.testing.assert_allclose(m.positions[:, 0, 0], want, atol=1e-6)
    np.testing.assert_allclose(Q.angle_between(m.quaternions[:, 0], Q.IDENTITY), t * np.pi / 2, atol=1e-6)
    # curve in the EARLIER key: ignored, the segment is linear
    m = sample_vmd(_vmd([("センター", 0, [0, 0, 0], I, ease), ("センター", 10, [10, 0, 0], I, LIN)]))
    np.testing.assert_allclose(m.positions[:, 0, 0], np.arange(11), atol=1e-6)


def test_rotation_curve_and_per_axis_curves():
    b = block(y=(0, 127, 0, 127), r=(127, 0, 127, 0))
    q10 = Q.from_axis_angle([1, 0, 0], 1.0)
    m = sample_vmd(_vmd([("頭", 0, [0, 0, 0], I, LIN), ("頭", 4, [4, 4, 4], q10, b)]))
    t = np.arange(5) / 4
    np.testing.assert_allclose(m.positions[:, 0, 0], 4 * t, atol=1e-9)   # X linear
    np.testing.assert_allclose(m.positions[:, 0, 1], [4 * reference_progress(v, 0, 1, 0, 1) for v in t], atol=1e-6)
    np.testing.assert_allclose(m.positions[:, 0, 2], 4 * t, atol=1e-9)
    ang = [reference_progress(v, 1, 0, 1, 0) * 1.0 for v in t]
    np.testing.assert_allclose(Q.angle_between(m.quaternions[:, 0], Q.IDENTITY), ang, atol=1e-6)


def test_holds_duplicates_and_bones():
    vmd = _vmd([("センター", 5, [1, 0, 0], I, LIN), ("センター", 8, [4, 0, 0], I, LIN),
                ("センター", 8, [7, 0, 0], I, LIN),              # same frame: the last one wins
                ("上半身", 2, [0, 0, 0], I, LIN)])
    m = sample_vmd(vmd, n_frames=12)
    assert m.bone_names == ["センター", "上半身"] and m.n_frames == 12
    np.testing.assert_allclose(m.positions[:6, 0, 0], 1)           # hold the first key before it
    np.testing.assert_allclose(m.positions[6, 0, 0], 3)            # 1 + (7-1)/3
    np.testing.assert_allclose(m.positions[8:, 0, 0], 7)           # hold the last key after it
    m2 = sample_vmd(vmd, bones=["上半身", "左足ＩＫ"])
    assert m2.bone_names == ["上半身", "左足ＩＫ"] and m2.n_frames == 9
    np.testing.assert_allclose(m2.quaternions[:, 1], np.tile(I, (9, 1)))
    np.testing.assert_allclose(m2.positions[:, 1], 0)


def test_slerp_takes_the_short_arc():
    qa = Q.from_axis_angle([0, 0, 1], 0.2)
    qb = -Q.from_axis_angle([0, 0, 1], 0.6)       # same rotation as +, opposite hemisphere
    m = sample_vmd(_vmd([("首", 0, [0, 0, 0], qa, LIN), ("首", 4, [0, 0, 0], qb, LIN)]))
    ang = Q.angle_between(m.quaternions[:, 0], Q.from_axis_angle([0, 0, 1], 0.0))
    np.testing.assert_allclose(ang, 0.2 + 0.4 * np.arange(5) / 4, atol=1e-9)


def test_fps_60():
    m = sample_vmd(_vmd([("センター", 0, [0, 0, 0], I, LIN), ("センター", 10, [10, 0, 0], I, LIN)]), fps=60)
    assert m.n_frames == 21 and m.fps == 60
    np.testing.assert_allclose(m.positions[:, 0, 0], np.arange(21) / 2)


def _naive_sample(vmd, name, frames):
    """Per-frame reference: scalar loop with brentq, for a cross-check on real data."""
    keys = vmd.keys_for_bone(name)
    order = np.argsort(keys["frame"], kind="stable")
    keys = keys[order]
    f = keys["frame"].astype(float)
    out_p, out_q = [], []
    for t in frames:
        j = np.searchsorted(f, t, "right") - 1
        if j < 0:
            j, k = 0, 0
        elif j >= len(f) - 1:
            j, k = len(f) - 1, len(f) - 1
        else:
            k = j + 1
        if k == j or f[k] == f[j]:
            out_p.append(keys["position"][j]); out_q.append(Q.normalize(keys["quaternion"][j])); continue
        u = (t - f[j]) / (f[k] - f[j])
        c = curves_from_interpolation(keys["interpolation"][k][None])[0]
        ys = [reference_progress(u, *c[a]) for a in range(4)]
        p0, p1 = keys["position"][j].astype(float), keys["position"][k].astype(float)
        out_p.append(p0 + (p1 - p0) * np.array(ys[:3]))
        out_q.append(Q.slerp(keys["quaternion"][j], keys["quaternion"][k], ys[3]))
    return np.array(out_p), np.array(out_q)


def test_real_dance_against_naive_reference():
    vmd = read_vmd(WAVEFILE)
    m = sample_vmd(vmd)
    frames = np.arange(0, m.n_frames, 7)
    for name in ["センター", "左足ＩＫ", "上半身", "右腕"]:
        p, q = _naive_sample(vmd, name, frames)
        b = m.bone_index(name)
        np.testing.assert_allclose(m.positions[frames, b], p, atol=1e-5)
        assert Q.angle_between(m.quaternions[frames, b], q).max() < 1e-5


def test_load_motion_and_round_trip():
    m = load_motion(WAVEFILE)
    vmd = read_vmd(WAVEFILE)
    assert m.model_name == "初音ミク" and m.n_frames == vmd.last_frame + 1 and m.fps == 30
    part = m.frames(0, 120)
    back = sample_vmd(motion_to_vmd(part))
    assert back.bone_names == part.bone_names and back.n_frames == 120
    np.testing.assert_allclose(back.positions, part.positions, atol=1e-5)
    assert Q.angle_between(back.quaternions, part.quaternions).max() < 1e-5


def test_names_that_decode_alike_are_one_bone():
    cut = "右スカートＡ".encode("cp932") + b"\x82"      # a lead byte cut by the 15-byte field
    full = "右スカートＡ".encode("cp932")
    keys = make_bone_keys([cut, full], [0, 10], [[0, 0, 0], [10, 0, 0]], [I, I], np.array([LIN, LIN]))
    vmd = VmdMotion(bone_keys=keys)
    assert vmd.bone_names == ["右スカートＡ"] and vmd.bone_key_counts() == {"右スカートＡ": 2}
    m = sample_vmd(vmd)
    assert m.bone_names == ["右スカートＡ"]
    np.testing.assert_allclose(m.positions[:, 0, 0], np.arange(11), atol=1e-9)


def test_bezier_progress_solves_each_distinct_sample_once_to_the_same_bits():
    """Repeated samples (a dance's keys share curves and spacings) are solved once; the result is the
    one every sample solved apart gives, bit for bit, duplicates, linear curves and the ends included."""
    from gpchoreo.io import bezier

    rng = np.random.default_rng(3)
    handles = rng.integers(0, 128, size=(40, 4)) / 127.0
    handles[:5, 1], handles[:5, 3] = handles[:5, 0], handles[:5, 2]            # linear curves
    pick = rng.integers(0, 40, size=5000)
    t = np.concatenate([rng.integers(0, 31, size=4000) / 30.0, rng.random(1000)])
    x1, y1, x2, y2 = handles[pick].T
    got = bezier.bezier_progress(t, x1, y1, x2, y2)
    todo = ~((x1 == y1) & (x2 == y2)) & (t > 0) & (t < 1)
    want = t.copy()
    want[todo] = bezier._bx(bezier._solve(t[todo], x1[todo], x2[todo], 1e-12, 60), y1[todo], y2[todo])
    assert np.array_equal(got, want)
    assert np.array_equal(got[~todo], t[~todo])
    assert np.all(np.abs(bezier._bx(bezier._solve(t[todo], x1[todo], x2[todo], 1e-12, 60), x1[todo], x2[todo])
                         - t[todo]) < 1e-9)
