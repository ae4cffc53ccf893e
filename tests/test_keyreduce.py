"""Keyframe reduction: far fewer keys, and re-sampling stays within tolerance of the dense motion."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import require_data
from gpchoreo.body import quat as Q
from gpchoreo.errors import ParameterError
from gpchoreo.io.bezier import curves_from_interpolation, interpolation_block
from gpchoreo.io.vmd import read_vmd_bytes, vmd_to_bytes
from gpchoreo.body.keyreduce import reduce_keys
from gpchoreo.body.motion import Motion, load_motion, sample_vmd

WAVEFILE = require_data() / "dances" / "wavefile" / "wavefile_v2.vmd"


@pytest.fixture(scope="module")
def dense():
    m = load_motion(WAVEFILE).frames(600, 900)   # 10 s of a real dance
    m.start_frame = 0
    return m


def _errors(vmd, m):
    r = sample_vmd(read_vmd_bytes(vmd_to_bytes(vmd)), bones=m.bone_names, n_frames=m.n_frames)
    return (np.abs(r.positions - m.positions).max(),
            np.rad2deg(Q.angle_between(r.quaternions, m.quaternions).max()))


@pytest.mark.parametrize("pos_tol,rot_tol", [(0.01, 0.5), (0.05, 2.0)])
def test_real_dance_reduced_within_tolerance(dense, pos_tol, rot_tol):
    vmd = reduce_keys(dense, pos_tol=pos_tol, rot_tol_deg=rot_tol)
    n_dense = dense.n_frames * dense.n_bones
    assert len(vmd.bone_keys) < n_dense / 10
    dp, dq = _errors(vmd, dense)
    assert dp <= pos_tol and dq <= rot_tol
    assert vmd.last_frame == dense.n_frames - 1
    assert set(vmd.bone_names) == set(dense.bone_names)


def test_looser_tolerance_fewer_keys(dense):
    assert len(reduce_keys(dense, 0.05, 2.0).bone_keys) < len(reduce_keys(dense, 0.01, 0.5).bone_keys)


def test_eased_motion_needs_two_keys():
    # one eased move (smoothstep) over 40 frames is one Bezier segment, not 40 keys
    u = np.linspace(0, 1, 41)
    ease = 3 * u ** 2 - 2 * u ** 3
    m = Motion.rest(["センター", "頭"], 41)
    m.positions[:, 0, 0] = 5 * ease
    m.quaternions[:, 1] = Q.from_axis_angle([0, 1, 0], np.pi / 3 * ease)
    vmd = reduce_keys(m, pos_tol=0.01, rot_tol_deg=0.5)
    counts = vmd.bone_key_counts()
    assert counts["センター"] <= 3 and counts["頭"] <= 3
    dp, dq = _errors(vmd, m)
    assert dp <= 0.01 and dq <= 0.5


def test_interpolation_block_inverse():
    c = np.array([[10, 20, 30, 40], [50, 60, 70, 80], [90, 100, 110, 120], [1, 2, 3, 4]])
    np.testing.assert_allclose(curves_from_interpolation(interpolation_block(c))[0] * 127, c)


def test_bad_parameters(dense):
    with pytest.raises(ParameterError):
        reduce_keys(dense, pos_tol=0)
    m = dense.copy()
    m.fps = 60
    with pytest.raises(ParameterError):
        reduce_keys(m)
