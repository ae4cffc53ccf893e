"""Left-right mirroring: an involution, and FK of the mirror is the X-mirror image of FK."""

from __future__ import annotations

import numpy as np
import pytest

from gpchoreo.body.mirror import mirror_motion, mirror_name, mirror_poses, pose_mirror_map
from gpchoreo.body.motion import load_motion
from gpchoreo.body.pose import PoseEncoder
from gpchoreo.body.kinematics import forward_kinematics
from gpchoreo.body.skeleton import standard_skeleton

from conftest import DATA

WAVEFILE = DATA / "dances" / "wavefile" / "wavefile_v2.vmd"


@pytest.fixture(scope="module")
def clip():
    m = load_motion(WAVEFILE)
    sel = slice(600, 690)   # 3 s of dancing, arms and legs moving
    from gpchoreo.body.motion import Motion
    return Motion(m.bone_names, m.positions[sel], m.quaternions[sel], fps=m.fps)


def test_names_swap_sides():
    assert mirror_name("左足ＩＫ") == "右足ＩＫ"
    assert mirror_name("右つま先ＩＫ") == "左つま先ＩＫ"
    assert mirror_name("上半身") == "上半身"


def test_mirror_twice_is_identity(clip):
    back = mirror_motion(mirror_motion(clip))
    assert back.bone_names == clip.bone_names
    np.testing.assert_array_equal(back.positions, clip.positions)
    np.testing.assert_array_equal(back.quaternions, clip.quaternions)


def test_mirror_changes_an_asymmetric_pose(clip):
    assert np.abs(mirror_motion(clip).quaternions - clip.quaternions).max() > 0.1


def test_standard_skeleton_is_symmetric():
    sk = standard_skeleton()
    for i, n in enumerate(sk.names):
        j = sk.index(mirror_name(n))
        np.testing.assert_allclose(sk.rest_positions[j] * [-1, 1, 1], sk.rest_positions[i], atol=1e-4)


@pytest.mark.parametrize("ik", [False, True])
def test_fk_of_mirror_is_mirror_image(clip, ik):
    sk = standard_skeleton()
    world, _ = forward_kinematics(clip, sk, ik=ik)
    world_m, _ = forward_kinematics(mirror_motion(clip), sk, ik=ik)
    partner = [sk.index(mirror_name(n)) for n in sk.names]
    expected = world[:, partner] * [-1.0, 1.0, 1.0]
    err = np.abs(world_m - expected).max()
    assert err < (1e-6 if not ik else 1e-3), err
    # and the image is not trivially the original (the dance is asymmetric)
    assert np.abs(world_m - world).max() > 0.5


def test_pose_mirror_matches_motion_mirror(clip):
    enc = PoseEncoder()
    a = mirror_poses(enc, enc.transform(clip))
    b = enc.transform(mirror_motion(clip))
    np.testing.assert_allclose(a, b, atol=1e-9)
    perm, sign = pose_mirror_map(enc)
    np.testing.assert_array_equal(perm[perm], np.arange(len(perm)))   # swapping sides twice
    np.testing.assert_allclose(mirror_poses(enc, a), enc.transform(clip), atol=1e-12)
