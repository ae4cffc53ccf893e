"""Editable output: a dense motion reduced to sparse VMD keys with fitted Bezier curves.

Greedy per bone: from the current key at frame i, the next key goes at the farthest
frame j (found by doubling, then bisection) for which one VMD segment i -> j -- four
fitted curves, positions per axis and rotation by slerp, exactly as
:func:`gpchoreo.body.motion.sample_vmd` plays it back -- stays within tolerance of every
dense frame in between. The curves use x handles (42, 85) / 127, which make x(s) almost
s, so the y handles are a linear least-squares fit to each channel's progress; the fit
is then checked on the quantised curve with the real solver, so the tolerance holds for
the written file, not just for the model of it.
"""

from __future__ import annotations

import numpy as np

from . import quat as Q
from ..errors import ParameterError
from ..io.bezier import bezier_progress, interpolation_block
from ..io.vmd import VmdMotion, encode_name, make_bone_keys

_X1, _X2 = 42, 85            # x handles: x(s) ~ s
#: Longest segment between two keys of a bone, frames (keeps each fit small).
MAX_SPAN = 300
_LINEAR = np.array([20, 20, 107, 107])


def _angle(a, b):
    """Rotation angle between unit quaternions (..., 4), without re-normalising (hot loop)."""
    return 2.0 * np.arccos(np.minimum(np.abs(np.sum(a * b, axis=-1)), 1.0))


def _slerp(a, b, t):
    """Short-arc slerp of unit quaternions a (4,), b (4,) at t (L,) -> (L, 4), as sample_vmd plays it."""
    d = float(np.dot(a, b))
    if d < 0:
        b, d = -b, -d
    if d > 0.9995:
        out = a[None] + t[:, None] * (b - a)[None]
    else:
        th = np.arccos(min(d, 1.0))
        out = (np.sin((1 - t) * th)[:, None] * a + np.sin(t * th)[:, None] * b) / np.sin(th)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


_S_CACHE: dict = {}


def _curve_parameter(span: int) -> np.ndarray:
    """s solving x(s) = u for the fixed x handles at u = 1/span .. (span-1)/span (cached)."""
    s = _S_CACHE.get(span)
    if s is None:
        u = np.arange(1, span) / float(span)
        # the Bezier with y handles 1/3, 2/3 is y = s: its progress *is* the curve parameter
        s = bezier_progress(u, _X1 / 127.0, 1.0 / 3.0, _X2 / 127.0, 2.0 / 3.0)
        _S_CACHE[span] = s
    return s


def _fit_segment(p, q, i, j, pos_tol, rot_tol):
    """Curves (4, 4) bytes for the segment i -> j of one bone, or None if out of tolerance.

    p : (n, 3) positions, q : (n, 4) quaternions (one bone, dense).
    """
    if j == i + 1:
        return np.tile(_LINEAR, (4, 1))
    t = np.arange(i + 1, j) - i
    u = t / float(j - i)
    dp = p[j] - p[i]
    prog = np.empty((len(u), 4))
    with np.errstate(divide="ignore", invalid="ignore"):
        prog[:, :3] = (p[i + 1:j] - p[i]) / dp
    ang_total = _angle(q[i], q[j])
    ang = _angle(q[i][None], q[i + 1:j])
    prog[:, 3] = ang / ang_total if ang_total > 1e-9 else u
    flat = np.concatenate([np.abs(dp) < 1e-9, [ang_total <= 1e-9]])
    prog[:, flat] = u[:, None]
    # y(u) - u^3 = 3u(1-u)^2 y1 + 3u^2(1-u) y2   (x(s) ~ s)
    a = np.stack([3 * u * (1 - u) ** 2, 3 * u ** 2 * (1 - u)], axis=1)
    ata = a.T @ a
    atb = a.T @ (prog - (u ** 3)[:, None])
    det = ata[0, 0] * ata[1, 1] - ata[0, 1] ** 2
    if det > 1e-12:                                  # 2x2 normal equations
        sol = np.array([[ata[1, 1], -ata[0, 1]], [-ata[0, 1], ata[0, 0]]]) @ atb / det
    else:                                            # one interior frame: minimum-norm
        sol = np.linalg.lstsq(a, prog - (u ** 3)[:, None], rcond=None)[0]      # (2, 4)
    y12 = np.minimum(np.maximum(np.rint(sol * 127), 0), 127)
    curves = np.empty((4, 4))
    curves[:, 0] = _X1
    curves[:, 1] = y12[0]
    curves[:, 2] = _X2
    curves[:, 3] = y12[1]
    curves[flat] = _LINEAR
    # All fitted channels share the x handles, so one solve of x(s) = u serves them all.
    sp = _curve_parameter(j - i)
    y12 = y12 / 127.0
    y = 3 * y12[0] * (sp * (1 - sp) ** 2)[:, None] + 3 * y12[1] * (sp ** 2 * (1 - sp))[:, None] \
        + (sp ** 3)[:, None]
    y[:, flat] = u[:, None]                                                # (L, 4)
    fit_p = p[i] + dp * y[:, :3]
    if np.abs(fit_p - p[i + 1:j]).max() > pos_tol:
        return None
    if _angle(_slerp(q[i], q[j], y[:, 3]), q[i + 1:j]).max() > rot_tol:
        return None
    return curves


def _reduce_bone(p, q, pos_tol, rot_tol, max_span):
    n = len(p)
    frames, curves = [0], [np.tile(_LINEAR, (4, 1))]
    if n == 1:
        return frames, curves
    # a bone that never leaves its first pose: keys at the ends only
    if (np.abs(p - p[0]).max() <= pos_tol
            and _angle(q[0][None], q).max() <= rot_tol):
        return [0, n - 1], [curves[0], np.tile(_LINEAR, (4, 1))]
    i = 0
    while i < n - 1:
        # doubling: the largest span known to fit, and the first known not to
        good, good_c = i + 1, _fit_segment(p, q, i, i + 1, pos_tol, rot_tol)
        step, bad = 2, None
        while True:
            j = min(i + step, n - 1, i + max_span)
            c = _fit_segment(p, q, i, j, pos_tol, rot_tol)
            if c is None:
                bad = j
                break
            good, good_c = j, c
            if j == n - 1 or j == i + max_span:
                break
            step *= 2
        if bad is not None:
            while bad - good > 1:
                mid = (good + bad) // 2
                c = _fit_segment(p, q, i, mid, pos_tol, rot_tol)
                if c is None:
                    bad = mid
                else:
                    good, good_c = mid, c
        frames.append(good)
        curves.append(good_c)
        i = good
    return frames, curves


def reduce_keys(motion, pos_tol: float = 0.01, rot_tol_deg: float = 0.5, model_name: str | None = None,
                max_span: int = MAX_SPAN) -> VmdMotion:
    """Sparse VMD keys with Bezier curves that replay ``motion`` within tolerance.

    Parameters
    ----------
    motion : Motion
        Dense motion at 30 fps.
    pos_tol : float
        Largest allowed per-axis position error, MMD units.
    rot_tol_deg : float
        Largest allowed rotation error, degrees.
    model_name : str, optional
        Header model name (default ``motion.model_name``).
    max_span : int
        Longest segment in frames (keeps each fit small).

    Returns
    -------
    VmdMotion
        Per bone a key at the first frame and at every frame the greedy fit needed; the
        last frame is always keyed. ``sample_vmd`` of it stays within the tolerances of
        ``motion`` at every frame (up to float32 storage).
    """
    if abs(motion.fps - 30.0) > 1e-9:
        raise ParameterError(f"reduce_keys needs a 30 fps motion, got {motion.fps}")
    if not (pos_tol > 0 and rot_tol_deg > 0):
        raise ParameterError("tolerances must be positive")
    rot_tol = np.deg2rad(rot_tol_deg)
    # Keys are stored as float32: leave room for their rounding inside the tolerance.
    pos_tol_fit = pos_tol - 1e-5 * max(1.0, float(np.abs(motion.positions).max(initial=0.0)))
    names, frames, pos, quat, interp = [], [], [], [], []
    for b, name in enumerate(motion.bone_names):
        p = motion.positions[:, b]
        q = Q.normalize(motion.quaternions[:, b])
        f, c = _reduce_bone(p, q, max(pos_tol_fit, pos_tol * 0.5), rot_tol * 0.999, max_span)
        f = np.asarray(f)
        names.append(np.full(len(f), encode_name(name, 15, "bone name"), dtype="S15"))
        frames.append(f + motion.start_frame)
        pos.append(p[f])
        quat.append(q[f])
        interp.append(interpolation_block(np.array(c)))
    keys = make_bone_keys(np.concatenate(names), np.concatenate(frames), np.concatenate(pos),
                          np.concatenate(quat), np.concatenate(interp))
    keys = keys[np.argsort(keys["frame"], kind="stable")]
    name = motion.model_name if model_name is None else model_name
    return VmdMotion(model_name_raw=encode_name(name or "", 20, "model name"), bone_keys=keys)
