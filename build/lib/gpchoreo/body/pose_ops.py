"""Operations on encoded pose arrays that respect which columns are quaternions.

Pose arrays are laid out by a :class:`gpchoreo.body.pose.PoseEncoder` (its ``columns_``: one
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


def pooled_scale(scale: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """Feature scale (d,) with every quaternion component on one pooled scale (their RMS), as a copy.

    Distances between poses divide each column by its scale; a quaternion's four components share
    one, so that a rotation's distance does not depend on which axis it turns about. ``groups`` is
    :func:`quat_groups` (n_bones, 4), possibly empty.
    """
    sc = np.array(scale, dtype=np.float64, copy=True)
    g = np.asarray(groups, dtype=np.int64).reshape(-1)
    if g.size:
        sc[g] = np.sqrt(np.mean(sc[g] ** 2))
    return sc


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


def blend(encoder, a: np.ndarray, b: np.ndarray, w, consistent: bool = False) -> np.ndarray:
    """Blend poses ``a`` and ``b`` (n, d) with weight ``w`` (n,) of ``b``: lerp positions, slerp rotations.

    Parameters
    ----------
    consistent : bool
        Put each bone's quaternions of ``b`` on ``a``'s hemisphere once for the whole run of
        frames (by the sign of their summed dot products) instead of frame by frame. Blending
        two rotations about half a turn apart, the per-frame shortest arc switches sides when
        their dot product crosses zero and the blend jumps by ~180 degrees in one frame; one
        sign for the run keeps the blend continuous.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    out = (1.0 - w[..., None]) * a + w[..., None] * b
    g = quat_groups(encoder)
    if len(g):
        qa, qb = quat.normalize(a[..., g]), quat.normalize(b[..., g])
        if consistent and qa.ndim == 3:
            sign = np.where(np.sum(qa * qb, axis=(0, 2)) < 0, -1.0, 1.0)      # (n_bones,)
            out[..., g] = _slerp_as_given(qa, qb * sign[None, :, None], w[..., None, None])
        else:
            out[..., g] = quat.slerp(qa, qb, w[..., None])
    return out


def _slerp_as_given(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Slerp from unit ``a`` to unit ``b`` along the arc through their given signs (no flipping)."""
    dot = np.clip(np.sum(a * b, axis=-1, keepdims=True), -1.0, 1.0)
    theta = np.arccos(dot)
    sin_t = np.sin(theta)
    small = sin_t < 1e-6
    safe = np.where(small, 1.0, sin_t)
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    wb = np.where(small, t, np.sin(t * theta) / safe)
    return quat.normalize(wa * a + wb * b)
