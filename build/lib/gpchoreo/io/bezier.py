"""MMD's interpolation curves: cubic Beziers from (0, 0) to (1, 1) with two handles.

A VMD bone key holds four curves (X, Y, Z position and rotation) in its 64-byte
interpolation block. Each curve has handles (x1, y1) and (x2, y2), stored as bytes
0..127 (scaled to 0..1). Row 0 of the block (bytes 0..15) is::

    X.x1 Y.x1 Z.x1 R.x1  X.y1 Y.y1 Z.y1 R.y1  X.x2 Y.x2 Z.x2 R.x2  X.y2 Y.y2 Z.y2 R.y2

and rows 1..3 (bytes 16..63) are row 0 shifted left by 1..3 bytes. MMD (since 7.40) puts
its per-key physics switch into bytes 2 and 3 of row 0 (0/0 or 99/15), so Z.x1 and R.x1
are read from their shifted copies in row 1 (bytes 17 and 18) whenever row 1 is the
shifted copy; all real files in ../shared/data agree with this reading.

Time progress t in [0, 1] maps to value progress y: solve x(s) = t for the curve
parameter s, then y = y(s).
"""

from __future__ import annotations

import numpy as np


def curves_from_interpolation(interp: np.ndarray) -> np.ndarray:
    """The four curves of bone keys.

    Parameters
    ----------
    interp : ndarray of uint8, shape (n, 64)

    Returns
    -------
    ndarray, shape (n, 4, 4), float64 in [0, 1]
        ``[key, curve (X, Y, Z, R), (x1, y1, x2, y2)]``.
    """
    interp = np.asarray(interp, dtype=np.uint8).reshape(-1, 64)
    row0 = interp[:, :16].astype(np.float64)
    row1 = interp[:, 16:32]
    # (n, 4 params, 4 curves) -> (n, curves, params)
    out = row0.reshape(-1, 4, 4).transpose(0, 2, 1).copy()
    shifted = np.all(row1[:, 3:15] == interp[:, 4:16], axis=1)
    out[:, 2, 0] = np.where(shifted, row1[:, 1], row0[:, 2])
    out[:, 3, 0] = np.where(shifted, row1[:, 2], row0[:, 3])
    return np.clip(out / 127.0, 0.0, 1.0)


def _bx(s, a, b):
    # one coordinate of the Bezier (0, a, b, 1)
    r = 1.0 - s
    return 3.0 * a * s * r * r + 3.0 * b * s * s * r + s * s * s


def _dbx(s, a, b):
    r = 1.0 - s
    return 3.0 * a * r * r + 6.0 * (b - a) * s * r + 3.0 * (1.0 - b) * s * s


def bezier_progress(t, x1, y1, x2, y2, tol: float = 1e-12, max_iter: int = 60) -> np.ndarray:
    """Value progress y for time progress t on the curve with handles (x1, y1), (x2, y2).

    Vectorised safeguarded Newton: each step keeps a bracket [lo, hi] around the root of
    x(s) - t and falls back to bisection when Newton would leave it (flat ends of extreme
    handles such as x1 = 0, x2 = 1). A linear curve (x1 == y1 and x2 == y2) returns t exactly.

    Each distinct (t, x1, x2, y1, y2) is solved once: a dance's keys share a few curves and spacings, so
    about one sample in nine is new (the shared corpus). The result is the same to the bit as solving
    every sample: the steps are elementwise, and the loop stops on the largest residual, which the
    distinct samples have as well.

    Parameters
    ----------
    t : array_like in [0, 1]
    x1, y1, x2, y2 : array_like in [0, 1], broadcastable to t

    Returns
    -------
    ndarray, the broadcast shape, float64
    """
    t, x1, y1, x2, y2 = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (t, x1, y1, x2, y2)))
    out = t.copy()
    todo = ~((x1 == y1) & (x2 == y2)) & (t > 0.0) & (t < 1.0)
    if not todo.any():
        return out
    cols = [v[todo] for v in (t, x1, x2, y1, y2)]
    order = np.lexsort(cols[::-1])
    new = np.ones(len(order), bool)
    for c in cols:
        cs = c[order]
        new[1:] |= cs[1:] != cs[:-1]
    inverse = np.empty(len(order), np.int64)
    inverse[order] = np.cumsum(new) - 1
    tt, a1, a2, b1, b2 = (c[order[new]] for c in cols)
    out[todo] = _bx(_solve(tt, a1, a2, tol, max_iter), b1, b2)[inverse]
    return out


def _solve(tt, a1, a2, tol: float, max_iter: int) -> np.ndarray:
    """The curve parameters s with x(s) = tt on the x-curves (0, a1, a2, 1): see :func:`bezier_progress`."""
    s = tt.copy()
    lo = np.zeros_like(s)
    hi = np.ones_like(s)
    for _ in range(max_iter):
        f = _bx(s, a1, a2) - tt
        if np.max(np.abs(f)) < tol:
            break
        lo = np.where(f < 0, s, lo)
        hi = np.where(f > 0, s, hi)
        d = _dbx(s, a1, a2)
        with np.errstate(divide="ignore", invalid="ignore"):
            sn = s - f / d
        bad = ~np.isfinite(sn) | (sn <= lo) | (sn >= hi)
        s = np.where(bad, 0.5 * (lo + hi), sn)
    return s


def interpolation_block(curves) -> np.ndarray:
    """The 64-byte VMD interpolation blocks for given curves (inverse of curves_from_interpolation).

    Parameters
    ----------
    curves : array_like of int 0..127, shape (n, 4, 4) or (4, 4)
        ``[key, curve (X, Y, Z, R), (x1, y1, x2, y2)]``.

    Returns
    -------
    ndarray of uint8, shape (n, 64)
        Row 0 as described in the module docstring (bytes 2 and 3 hold Z.x1 and R.x1, as
        MMD before 7.40 and most tools write them), rows 1..3 its shifted copies.
    """
    c = np.clip(np.rint(np.asarray(curves, dtype=np.float64)), 0, 127).astype(np.uint8).reshape(-1, 4, 4)
    row0 = c.transpose(0, 2, 1).reshape(-1, 16)          # param-major: x1 of X,Y,Z,R, then y1...
    out = np.zeros((len(c), 4, 16), dtype=np.uint8)
    for r in range(4):
        out[:, r, :16 - r] = row0[:, r:]
    return out.reshape(-1, 64)
