"""MMD's camera: camera keys -> the camera at any time, and points projected through it.

A VMD camera key (:data:`gpchoreo.io.vmd.CAMERA_DTYPE`) holds a target point, three Euler angles, a signed
distance and a vertical field of view. Between two keys every channel follows the later key's curve (six
curves: target X, Y, Z, rotation, distance, fov); keys one frame apart do not interpolate: the camera holds
the first key's values until the second key's frame, which is how MMD cuts.

The camera in MMD space (left-handed, Y up; the model faces -Z), as MMD and babylon-mmd compose it::

    R     = Ry(-ry) @ Rx(-rx) @ Rz(-rz)          (yaw outermost; right-hand-rule matrices on the coordinates)
    eye   = target + R @ (0, 0, distance)        (distance < 0: in front of a model facing -Z)
    right, up, forward = R @ x, R @ y, R @ z     (the camera looks along +forward)

three.js r171's ``MMDLoader.buildCameraAnimation`` composes it differently (``eye = q (target + (0, 0, -d))``
with ``q`` in XYZ order, and the eye interpolated along a chord); the viewer page therefore builds its camera
from three.js's own curve tracks of target, rotation, distance and fov, composed as above
(``show/web/viewer.js``, checked in ``tests/test_camera_browser.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..io.bezier import bezier_progress
from ..io.vmd import CAMERA_DTYPE

__all__ = ["CameraPath", "camera_at", "camera_axes", "camera_keys_sorted", "project", "ASPECT", "VMD_FPS"]

VMD_FPS = 30.0
#: Width / height of the image in_frame and the previews use.
ASPECT = 16.0 / 9.0
#: The nearest depth MMD draws (its near plane is about this far in front of the eye).
NEAR = 0.5


@dataclass(frozen=True)
class CameraPath:
    """The camera at a series of times (MMD space).

    Attributes
    ----------
    target : ndarray, shape (n, 3)
        The point the camera orbits and looks at, MMD units.
    rotation : ndarray, shape (n, 3)
        Euler angles (x pitch, y yaw, z roll) in radians, as stored in the keys.
    distance : ndarray, shape (n,)
        Signed distance from the target along the camera's z axis (negative: in front).
    fov : ndarray, shape (n,)
        Vertical field of view, degrees.
    """

    target: np.ndarray
    rotation: np.ndarray
    distance: np.ndarray
    fov: np.ndarray

    def __len__(self) -> int:
        return len(self.distance)

    @property
    def matrices(self) -> np.ndarray:
        """R per time, shape (n, 3, 3): columns right, up, forward."""
        return camera_axes(self.rotation)

    @property
    def eye(self) -> np.ndarray:
        """Camera positions, shape (n, 3)."""
        return self.target + self.matrices[:, :, 2] * self.distance[:, None]


def camera_keys_sorted(keys) -> np.ndarray:
    """The keys by frame; of several keys on one frame the last in file order wins (as MMD keeps one).

    Parameters
    ----------
    keys : structured ndarray of CAMERA_DTYPE, shape (n,)

    Raises
    ------
    ParameterError
        No keys.
    """
    keys = np.asarray(keys)
    if keys.dtype != CAMERA_DTYPE:
        keys = keys.astype(CAMERA_DTYPE)
    if len(keys) == 0:
        raise ParameterError("the motion has no camera keys")
    order = np.argsort(keys["frame"], kind="stable")
    k = keys[order]
    last = np.append(k["frame"][1:] != k["frame"][:-1], True)
    return k[last]


def _rot(axis: int, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    m = np.zeros(angle.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[..., axis, axis] = 1.0
    m[..., i, i] = c
    m[..., j, j] = c
    m[..., i, j] = -s
    m[..., j, i] = s
    return m


def camera_axes(rotation) -> np.ndarray:
    """R = Ry(-ry) Rx(-rx) Rz(-rz) per row of ``rotation`` (radians, shape (n, 3)); shape (n, 3, 3)."""
    r = np.asarray(rotation, dtype=np.float64).reshape(-1, 3)
    return _rot(1, -r[:, 1]) @ _rot(0, -r[:, 0]) @ _rot(2, -r[:, 2])


def camera_at(keys, times) -> CameraPath:
    """The camera of ``keys`` at ``times``.

    Parameters
    ----------
    keys : structured ndarray of CAMERA_DTYPE, shape (n_keys,)
    times : array_like, shape (n,)
        Seconds on the motion's timeline (frame / 30); before the first key the first key holds, after the
        last key the last.

    Returns
    -------
    CameraPath
    """
    k = camera_keys_sorted(keys)
    frames = k["frame"].astype(np.float64)
    f = np.asarray(times, dtype=np.float64).reshape(-1) * VMD_FPS
    # float32 key times (three.js) and frame / 30 round trips: a time a hair before a key is that key
    f = np.where(np.abs(f - np.rint(f)) < 1e-6, np.rint(f), f)
    nxt = np.clip(np.searchsorted(frames, f, side="right"), 1, max(len(k) - 1, 1))
    prv = nxt - 1
    if len(k) == 1:
        nxt = prv
    span = frames[nxt] - frames[prv]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(span > 1.0, (f - frames[prv]) / np.where(span > 0, span, 1.0),
                     (f >= frames[nxt]).astype(np.float64))   # a cut: held, then the next key at its frame
    u = np.clip(u, 0.0, 1.0)
    # the later key's six curves; bytes (x1, x2, y1, y2) per curve
    c = k["interpolation"][nxt].reshape(-1, 6, 4).astype(np.float64) / 127.0
    s = bezier_progress(u[:, None], c[:, :, 0], c[:, :, 2], c[:, :, 1], c[:, :, 3])   # (n, 6)

    def lerp(a, b, w):
        return a + (b - a) * w

    a, b = k[prv], k[nxt]
    target = lerp(a["position"].astype(np.float64), b["position"].astype(np.float64), s[:, :3])
    rotation = lerp(a["rotation"].astype(np.float64), b["rotation"].astype(np.float64), s[:, 3:4])
    distance = lerp(a["distance"].astype(np.float64), b["distance"].astype(np.float64), s[:, 4])
    fov = lerp(a["view_angle"].astype(np.float64), b["view_angle"].astype(np.float64), s[:, 5])
    return CameraPath(target=target, rotation=rotation, distance=distance, fov=fov)


def project(cam: CameraPath, points, aspect: float = ASPECT):
    """Points seen through the camera: normalised image coordinates and depth.

    Parameters
    ----------
    cam : CameraPath
        ``n`` cameras.
    points : array_like, shape (n, m, 3)
        World points in MMD space, ``m`` per camera.
    aspect : float
        Image width / height.

    Returns
    -------
    xy : ndarray, shape (n, m, 2)
        -1..1 across the image (x to the right, y up) for points inside it.
    depth : ndarray, shape (n, m)
        Distance in front of the eye along the view axis (<= 0: behind the camera).
    """
    p = np.asarray(points, dtype=np.float64)
    rel = p - cam.eye[:, None, :]
    local = np.einsum("nij,nmi->nmj", cam.matrices, rel)       # R^T (p - eye): right, up, forward
    depth = local[..., 2]
    half = np.tan(np.radians(cam.fov) / 2.0)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        y = local[..., 1] / (depth * half)
        x = local[..., 0] / (depth * half * aspect)
    xy = np.stack([x, y], axis=-1)
    return np.where(np.isfinite(xy), xy, np.inf), depth


def inside(xy, depth, margin: float = 0.0) -> np.ndarray:
    """Points in front of the near plane and inside the image shrunk by ``margin`` (share of the half-size)."""
    lim = 1.0 - margin
    return (depth > NEAR) & (np.abs(xy[..., 0]) <= lim) & (np.abs(xy[..., 1]) <= lim)
