"""PoseEncoder and fold_root: round trips on real dances, folding preserves world poses."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import DATA
from gpchoreo.body import quat as Q
from gpchoreo.errors import ParameterError
from gpchoreo.body.skeleton import load_skeleton, standard_skeleton
from gpchoreo.body.motion import Motion, load_motion
from gpchoreo.body.pose import DEFAULT_BONES, DEFAULT_POSITION_BONES, PoseEncoder, fold_root
from gpchoreo.body.kinematics import forward_kinematics

PMX = DATA / "models" / "tsumi_miku_v4" / "tsumi_miku_v4.pmx"
CHECK = ["上半身", "頭", "左手首", "右手首", "下半身", "左足首", "右足首", "左つま先", "右つま先"]
# Real dances that move 全ての親 (step, rough) or グルーブ / 足IK親 (tricolor, glass_bead).
FOLD_DANCES = ["step/1_step-motion1.vmd", "rough/GFRIEND_Rough.vmd",
               "tricolor/tricolor-motion-yyb-miku-default.vmd",
               "glass_bead/Glass Bead - Motion [LadieAlien].vmd"]


@pytest.fixture(scope="module")
def tsumi():
    return load_skeleton(PMX)


def test_default_table():
    enc = PoseEncoder()
    assert enc.n_dims_ == 73 == 3 * len(DEFAULT_POSITION_BONES) + 4 * len(DEFAULT_BONES)
    assert enc.columns_[0] == ("センター", "pos", "x")
    assert enc.columns_[9] == ("センター", "quat", "x")
    assert enc.columns_[-1] == ("右足ＩＫ", "quat", "w")
    assert len(enc.columns_) == enc.n_dims_
    cfg = json.loads(json.dumps(enc.get_config()))
    enc2 = PoseEncoder.from_config(cfg)
    assert enc2.columns_ == enc.columns_ and enc2.fold == enc.fold
    with pytest.raises(ParameterError):
        PoseEncoder.from_config({"schema": 99, "bones": [], "position_bones": []})
    with pytest.raises(ParameterError):
        PoseEncoder(bones=["頭", "頭"])


def _random_root_motion(n=20, seed=0):
    rng = np.random.default_rng(seed)
    names = ["全ての親", "センター", "グルーブ", "上半身", "左足IK親", "左足ＩＫ", "右足ＩＫ", "左腕"]
    m = Motion.rest(names, n)
    m.positions[:] = rng.normal(scale=2.0, size=m.positions.shape)
    m.quaternions[:] = Rotation.random(n * len(names), random_state=seed).as_quat().reshape(n, -1, 4)
    return m


@pytest.mark.parametrize("which", ["standard", "tsumi"])
def test_fold_preserves_world_synthetic(which, tsumi):
    sk = standard_skeleton() if which == "standard" else tsumi
    m = _random_root_motion()
    f = fold_root(m, sk)
    for b in ("全ての親", "グルーブ", "左足IK親"):
        j = f.bone_index(b)
        assert np.all(f.positions[:, j] == 0) and np.allclose(f.quaternions[:, j], Q.IDENTITY)
    a, ar = forward_kinematics(m, sk)
    b, br = forward_kinematics(f, sk)
    idx = [sk.index(n) for n in CHECK + ["左足ＩＫ", "右足ＩＫ"]]
    np.testing.assert_allclose(b[:, idx], a[:, idx], atol=1e-9)
    np.testing.assert_allclose(Q.angle_between(ar[:, idx], br[:, idx]), 0, atol=1e-6)
    # The fold really moved something into センター.
    assert not np.allclose(f.positions[:, f.bone_index("センター")], m.positions[:, m.bone_index("センター")])


@pytest.mark.parametrize("rel", FOLD_DANCES)
def test_fold_preserves_world_real(rel, tsumi):
    m = load_motion(DATA / "dances" / rel)
    m = m.frames(0, min(m.n_frames, 900))
    f = fold_root(m, tsumi)
    a, _ = forward_kinematics(m, tsumi)
    b, _ = forward_kinematics(f, tsumi)
    idx = [tsumi.index(n) for n in CHECK]
    assert np.abs(b[:, idx] - a[:, idx]).max() < 1e-6


def test_transform_round_trip_real():
    enc = PoseEncoder()
    for rel in FOLD_DANCES[:2] + ["wavefile/wavefile_v2.vmd", "galaxias/galaxias_miku_v2.vmd"]:
        m = load_motion(DATA / "dances" / rel)
        poses = enc.transform(m)
        assert poses.shape == (m.n_frames, 73) and np.all(np.isfinite(poses))
        back = enc.inverse_transform(poses, fps=m.fps, model_name="x")
        assert back.bone_names == enc.bone_names_ and back.model_name == "x"
        ref = fold_root(m)
        for b in enc.bones:
            j = ref.bone_index(b)
            want = ref.quaternions[:, j] if j is not None else np.tile(Q.IDENTITY, (m.n_frames, 1))
            got = back.quaternions[:, back.bone_index(b)]
            assert Q.angle_between(want, got).max() < 1e-6, (rel, b)
        for b in enc.position_bones:
            np.testing.assert_allclose(back.positions[:, back.bone_index(b)],
                                       ref.positions[:, ref.bone_index(b)], atol=1e-9)
        # Quaternion columns: w >= 0 at frame 0 and no sign jumps between frames.
        q = poses[:, 9:].reshape(m.n_frames, -1, 4)
        assert np.all(q[0, :, 3] >= 0)
        assert np.all(np.sum(q[1:] * q[:-1], axis=-1) >= 0)


def test_missing_bones_at_rest_and_custom_table():
    m = Motion.rest(["頭"], 4)
    m.quaternions[:, 0] = -Q.from_axis_angle([1, 0, 0], 0.3)  # w < 0: flipped on encode
    enc = PoseEncoder(bones=["頭", "首"], position_bones=["センター"], fold=False)
    p = enc.transform(m)
    assert p.shape == (4, 11)
    np.testing.assert_allclose(p[:, :3], 0)
    np.testing.assert_allclose(p[:, 3:7], np.tile(Q.from_axis_angle([1, 0, 0], 0.3), (4, 1)))
    np.testing.assert_allclose(p[:, 7:], np.tile(Q.IDENTITY, (4, 1)))
    back = enc.inverse_transform(p * 3.0)  # not unit: renormalised
    np.testing.assert_allclose(np.linalg.norm(back.quaternions, axis=-1), 1.0)
    with pytest.raises(ParameterError):
        enc.inverse_transform(np.zeros((3, 5)))
    with pytest.raises(ParameterError):
        enc.inverse_transform(np.full((3, 11), np.nan))


def test_bar_normalise():
    enc = PoseEncoder()
    m = load_motion(DATA / "dances" / "wavefile" / "wavefile_v2.vmd").frames(300, 360)
    p = enc.transform(m)
    rel, off = enc.bar_normalise(p)
    c = enc.position_bones.index("センター")
    np.testing.assert_allclose(rel[:, 3 * c].mean(), 0, atol=1e-9)
    np.testing.assert_allclose(rel[:, 3 * c + 2].mean(), 0, atol=1e-9)
    assert off[1] == 0 and off[0] == pytest.approx(p[:, 0].mean())
    # Y stays absolute, quaternions untouched, feet shifted by the same offset.
    np.testing.assert_array_equal(rel[:, 1::3][:, :3], p[:, 1::3][:, :3])
    np.testing.assert_array_equal(rel[:, 9:], p[:, 9:])
    np.testing.assert_allclose(rel[:, 3] - p[:, 3], -off[0])
    np.testing.assert_allclose(enc.bar_denormalise(rel, off), p, atol=1e-12)
