"""Forward kinematics, leg IK and the standard skeleton."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import DATA
from gpchoreo.body import quat as Q
from gpchoreo.body.motion import Motion, load_motion
from gpchoreo.body.kinematics import forward_kinematics
from gpchoreo.body.skeleton import standard_skeleton



def _motion(bones, n=1):
    return Motion.rest(bones, n)


def test_standard_skeleton_matches_miku(miku):
    sk = standard_skeleton()
    for name in ("全ての親", "センター", "グルーブ", "上半身", "上半身2", "首", "頭", "下半身",
                 "左肩", "右腕", "左ひじ", "右手首", "左足", "右ひざ", "左足首", "右つま先",
                 "左足ＩＫ", "右つま先ＩＫ"):
        assert name in sk
    assert sk.names[sk.parents[sk.index("グルーブ")]] == "センター"
    assert sk.names[sk.parents[sk.index("左足ＩＫ")]] == "左足IK親"
    assert sk.names[sk.parents[sk.index("左足IK親")]] == "全ての親"
    for i, name in enumerate(sk.names):
        if name in miku:
            np.testing.assert_allclose(sk.rest_positions[i], miku.rest_positions[miku.index(name)],
                                       atol=0.01, err_msg=name)
    assert len(sk.ik_chains) == 4
    assert sk.english_names[sk.index("センター")] == "center"


@pytest.mark.parametrize("which", ["standard", "miku", "tsumi"])
def test_rest_pose_is_rest(which, miku, tsumi):
    sk = {"standard": standard_skeleton(), "miku": miku, "tsumi": tsumi}[which]
    wp, wr = forward_kinematics(_motion(["センター", "not a bone"], 2), sk)
    assert wp.shape == (2, sk.n_bones, 3) and wr.shape == (2, sk.n_bones, 4)
    # At rest the IK goals sit on (or within 0.02 of) their targets, so nothing moves much.
    np.testing.assert_allclose(wp[0], sk.rest_positions, atol=0.03)
    np.testing.assert_allclose(forward_kinematics(_motion(["センター"]), sk, ik=False)[0][0],
                               sk.rest_positions, atol=1e-12)


def test_fk_matches_matrix_chain():
    """Plain FK against an independent composition of 4x4 matrices (scipy rotations)."""
    sk = standard_skeleton()
    rng = np.random.default_rng(0)
    names = list(sk.names)
    n = 5
    m = _motion(names, n)
    m.quaternions[:] = Rotation.random(n * len(names), random_state=1).as_quat().reshape(n, -1, 4)
    m.positions[:] = rng.normal(size=m.positions.shape)
    wp, wr = forward_kinematics(m, sk, ik=False)
    for f in range(n):
        world = {}
        for b in sk.deform_order():
            T = np.eye(4)
            T[:3, :3] = Rotation.from_quat(m.quaternions[f, b]).as_matrix()
            p = sk.parents[b]
            off = sk.rest_positions[b] - (sk.rest_positions[p] if p >= 0 else 0)
            T[:3, 3] = off + m.positions[f, b]
            world[b] = world[p] @ T if p >= 0 else T
            np.testing.assert_allclose(wp[f, b], world[b][:3, 3], atol=1e-9)
            np.testing.assert_allclose(Rotation.from_quat(wr[f, b]).as_matrix(), world[b][:3, :3],
                                       atol=1e-9)


def test_motion_bone_order_and_unknown_bones():
    sk = standard_skeleton()
    m = Motion(["unknown", "左腕"], np.zeros((1, 2, 3)),
               np.array([[[0, 0, 0, 1], Q.from_axis_angle([0, 0, 1], -np.pi / 2)]]))
    wp, _ = forward_kinematics(m, sk, ik=False)
    arm, elbow = sk.index("左腕"), sk.index("左ひじ")
    off = sk.rest_positions[elbow] - sk.rest_positions[arm]
    # -90 deg about Z turns the arm's +X offset to -Y (the arm hangs down).
    expect = sk.rest_positions[arm] + np.array([off[1], -off[0], off[2]])
    np.testing.assert_allclose(wp[0, elbow], expect, atol=1e-9)


def _leg_motion(sk, ik_offset, center=(0, 0, 0)):
    m = _motion(["センター", "左足ＩＫ", "右足ＩＫ"], len(ik_offset))
    m.positions[:, 0] = center
    m.positions[:, 1] = ik_offset
    return m


@pytest.mark.parametrize("which", ["standard", "miku", "tsumi"])
def test_leg_ik_lands_feet_and_knee_bends_forward(which, miku, tsumi):
    sk = {"standard": standard_skeleton(), "miku": miku, "tsumi": tsumi}[which]
    # Feet lifted, forward, backward, sideways; the centre lowered so all are reachable.
    offs = np.array([[0, 2, 0], [0, 3, -2], [0.5, 1, 2], [1.5, 0.5, 0], [0, 0, 0]], float)
    m = _leg_motion(sk, offs, center=(0, -1.5, 0))
    wp, wr = forward_kinematics(m, sk)
    ankle, goal = sk.index("左足首"), sk.index("左足ＩＫ")
    err = np.linalg.norm(wp[:, ankle] - wp[:, goal], axis=-1)
    assert err.max() < 1e-3, err
    hip, knee = sk.index("左足"), sk.index("左ひざ")
    for f in range(len(offs)):
        h, k, a = wp[f, hip], wp[f, knee], wp[f, ankle]
        # The knee lies in front (-Z) of the hip-ankle line: legs bend like a human's.
        t = np.dot(k - h, a - h) / np.dot(a - h, a - h)
        assert (k - (h + t * (a - h)))[2] < 0.0
    # The right foot, whose goal did not move, stays where it was.
    np.testing.assert_allclose(wp[:, sk.index("右足首")], wp[:, sk.index("右足ＩＫ")], atol=0.03)
    # Without IK the leg just follows the lowered centre.
    wp0, _ = forward_kinematics(m, sk, ik=False)
    assert np.all(wp0[:, ankle, 1] < sk.rest_positions[ankle, 1])


def test_leg_ik_unreachable_points_at_goal():
    sk = standard_skeleton()
    m = _leg_motion(sk, np.array([[0, -6.0, -3.0]]))
    wp, _ = forward_kinematics(m, sk)
    h, k, a, g = (wp[0, sk.index(n)] for n in ("左足", "左ひざ", "左足首", "左足ＩＫ"))
    d = (a - h) / np.linalg.norm(a - h)
    np.testing.assert_allclose(d, (g - h) / np.linalg.norm(g - h), atol=1e-3)
    leg = np.linalg.norm(sk.rest_positions[sk.index("左足")] - sk.rest_positions[sk.index("左ひざ")]) \
        + np.linalg.norm(sk.rest_positions[sk.index("左ひざ")] - sk.rest_positions[sk.index("左足首")])
    assert np.linalg.norm(a - h) == pytest.approx(leg, rel=1e-3)


def test_toe_ik_points_toe(miku):
    m = _motion(["左つま先ＩＫ"], 1)
    m.positions[0, 0] = [0, 1.0, 0]  # toe target raised: the foot tips up
    wp, _ = forward_kinematics(m, miku)
    toe = wp[0, miku.index("左つま先")]
    assert toe[1] > 0.5
    np.testing.assert_allclose(wp[0, miku.index("左足首")], miku.rest_positions[miku.index("左足首")],
                               atol=1e-6)


def test_append_rotation(tsumi):
    sk = tsumi
    q = Q.from_axis_angle([0, 0, 1], 0.4)
    m = Motion(["左肩P", "両目"], np.zeros((1, 2, 3)), np.array([[q, q]]))
    wp, wr = forward_kinematics(m, sk, ik=False)
    # 左肩C appends 左肩P at rate -1: the arm keeps its world orientation.
    np.testing.assert_allclose(np.abs(wr[0, sk.index("左腕"), 3]), 1.0, atol=1e-9)
    # The eyes copy 両目 (rate 1) on top of the head's rotation.
    np.testing.assert_allclose(Q.angle_between(wr[0, sk.index("左目")], q), 0.0, atol=1e-7)


def test_real_dance_sanity(miku):
    standing = load_motion(DATA / "non_dance" / "Realistic Standing.vmd")
    wp, _ = forward_kinematics(standing.frames(0, 1), miku)
    for side in "左右":
        assert abs(wp[0, miku.index(side + "つま先"), 1]) < 0.3
        assert abs(wp[0, miku.index(side + "足首"), 1] - miku.rest_positions[miku.index("左足首"), 1]) < 0.3
    dance = load_motion(DATA / "dances" / "wavefile" / "wavefile_v2.vmd").frames(0, 900)
    wp, wr = forward_kinematics(dance, miku)
    assert np.all(wp[:, miku.index("頭"), 1] > wp[:, miku.index("首"), 1])
    for side in "左右":
        h = wp[:, miku.index(side + "足")]
        g = wp[:, miku.index(side + "足ＩＫ")]
        a = wp[:, miku.index(side + "足首")]
        reach = np.linalg.norm(g - h, axis=-1)
        ok = reach < 0.99 * 9.41  # the leg length of miku_v2
        assert ok.mean() > 0.3
        assert np.linalg.norm(a - g, axis=-1)[ok].max() < 1e-3
        # Elbows bend forwards: in the frame of the elbow's parent (the upper arm, which at
        # rest points sideways), the forearm points to the front (-Z) or sideways, never far
        # backwards (+Z) -- a sign error in FK or in the quaternion order would flip this.
        el = miku.index(side + "ひじ")
        fore = Q.rotate(Q.conjugate(wr[:, miku.parents[el]]), wp[:, miku.index(side + "手首")] - wp[:, el])
        fz = fore[:, 2] / np.linalg.norm(fore, axis=-1)
        assert np.median(fz) < -0.2
        assert np.percentile(fz, 99) < 0.5
    np.testing.assert_allclose(np.linalg.norm(wr, axis=-1), 1.0, atol=1e-9)


def test_clamp_euler_matches_scipy():
    from gpchoreo.body.kinematics import _clamp_euler

    q = Rotation.random(500, random_state=3).as_quat()
    lo, hi = np.array([-0.3, -0.2, -1.0]), np.array([0.5, 0.1, 0.2])
    want = Rotation.from_euler("XYZ", np.clip(Rotation.from_quat(q).as_euler("XYZ"), lo, hi)).as_quat()
    np.testing.assert_allclose(Q.angle_between(_clamp_euler(q, lo, hi), want), 0, atol=1e-6)


def test_limited_link_ik_respects_limits(tsumi):
    # tsumi's 肩IK chains have 2-axis Euler limits; after FK the link stays inside them.
    m = load_motion(DATA / "dances" / "tricolor" / "tricolor-motion-yyb-miku-default.vmd").frames(0, 300)
    wp, wr = forward_kinematics(m, tsumi)
    for c in tsumi.ik_chains:
        for link in c.links:
            if link.limit_min is None or tsumi.names[c.bone].endswith("足ＩＫ"):
                continue
            p = tsumi.parents[link.bone]
            local = Q.multiply(Q.conjugate(wr[:, p]), wr[:, link.bone])
            e = Rotation.from_quat(local).as_euler("XYZ")
            assert np.all(e >= link.limit_min - 1e-6) and np.all(e <= link.limit_max + 1e-6)
