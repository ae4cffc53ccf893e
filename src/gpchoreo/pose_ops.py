"""Operations on encoded pose arrays that respect which columns are quaternions.

Pose arrays are laid out by a :class:`gpchoreo.pose.PoseEncoder` (its ``columns_``: one
``(bone, kind, component)`` per column, kind ``"pos"`` or ``"quat"``). Averaging or regressing
quaternion columns leaves non-unit quaternions; blending them linearly is not a rotation blend.
These helpers do it right.
"""

from __future__ import annotations

import numpy as np

from . import quat


def quat_groups(encoder) -> np.ndarray:
    """Column indices of each bone's quaternion, shape (n_quat_bones, 4), in x, y, z, w order."""
    groups: dict[str, dict[str, int]] = {}
    for col, (bone, kind, comp) in enumerate(encoder.columns_):
        if kind == "quat":
            groups.setdefault(bone, {})[str(comp)] = col
    order = ("x", "y", "z", "w")
    rows = []
    for comps in groups.values():
        if all(c in comps for c in order):
            rows.append([comps[c] for c in order])
        else:  # components given as 0..3
            rows.append([comps[str(i)] for i in range(4)])
    return np.asarray(rows, dtype=np.int64).reshape(-1, 4)


def renormalise(encoder, poses: np.ndarray) -> np.ndarray:
    """Poses (..., d) with every quaternion scaled back to unit length."""
    out = np.array(poses, dtype=np.float64, copy=True)
    g = quat_groups(encoder)
    if len(g):
        out[..., g] = quat.normalize(out[..., g])
    return out


def rest_pose(encoder) -> np.ndarray:
    """The standing pose (zero offsets, identity rotations), shape (d,)."""
    d = len(encoder.columns_)
    rest = np.zeros(d)
    g = quat_groups(encoder)
    if len(g):
        rest[g[:, 3]] = 1.0
    return rest


def blend(encoder, a: np.ndarray, b: np.ndarray, w) -> np.ndarray:
    """Blend poses ``a`` and ``b`` (n, d) with weight ``w`` (n,) of ``b``: lerp positions, slerp rotations."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    out = (1.0 - w[..., None]) * a + w[..., None] * b
    g = quat_groups(encoder)
    if len(g):
        out[..., g] = quat.slerp(a[..., g], b[..., g], w[..., None])
    return out
