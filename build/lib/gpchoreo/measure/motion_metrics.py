"""Motion quality metrics on world joint positions: joint speed, smoothness at bar joins, foot contact, energy.

Every function takes world joint positions ``positions`` of shape ``(n_frames, n_joints, 3)``
(MMD units, Y up; e.g. from :func:`gpchoreo.body.kinematics.forward_kinematics`), the frame rate
``fps`` and, where needed, times in seconds. None of them returns a silent NaN: inputs that
leave a metric undefined raise :class:`~gpchoreo.errors.ParameterError` with a message saying
what is missing; degenerate but meaningful cases (a motion that never moves) get a documented value.

References
----------
- Tseng, Castellon, Liu, "EDGE: Editable Dance Generation From Music", CVPR 2023
  (Physical Foot Contact score).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import ParameterError

#: Speeds below this (MMD units per second) count as standing still.
STILL_SPEED = 1e-6


# ----------------------------------------------------------------------------- helpers

def _check_positions(positions, fps, min_frames: int = 2) -> np.ndarray:
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 3 or p.shape[2] != 3:
        raise ParameterError(f"positions must have shape (n_frames, n_joints, 3), got {p.shape}")
    if p.shape[1] < 1:
        raise ParameterError("positions have no joints")
    if p.shape[0] < min_frames:
        raise ParameterError(f"need at least {min_frames} frames, got {p.shape[0]}")
    if not np.all(np.isfinite(p)):
        raise ParameterError("positions contain NaN or infinite values")
    if not (np.isfinite(fps) and fps > 0):
        raise ParameterError(f"fps must be positive, got {fps}")
    return p


def _check_times(times, what: str) -> np.ndarray:
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(t)):
        raise ParameterError(f"{what} contain NaN or infinite values")
    return np.sort(t)


def mean_joint_speed(positions, fps: float) -> np.ndarray:
    """Mean over joints of each joint's speed between consecutive frames.

    Parameters
    ----------
    positions : ndarray, shape (n_frames, n_joints, 3)
    fps : float

    Returns
    -------
    speed : ndarray, shape (n_frames - 1,)
        Units per second; sample ``i`` is the speed between frames ``i`` and ``i + 1`` and so
        sits at time ``(i + 0.5) / fps``.
    """
    p = _check_positions(positions, fps)
    return np.linalg.norm(np.diff(p, axis=0), axis=2).mean(axis=1) * fps


# ----------------------------------------------------------------------------- smoothness

def _percentiles(x: np.ndarray, prefix: str, out: dict) -> None:
    for q in (50, 95, 99):
        out[f"{prefix}_p{q}"] = float(np.percentile(x, q))


def _ratio(a: float, b: float) -> float:
    if b > 0:
        return a / b
    return 1.0 if a == 0 else float("inf")


def join_smoothness(positions, fps: float, boundary_times) -> dict:
    """Joint acceleration and jerk at bar boundaries against inside bars.

    A generated dance is stitched bar by bar; a bad join shows as a spike of acceleration and
    jerk at the bar line. Per frame ``t`` we take the mean over joints of

    - acceleration ``|p[t+1] - 2 p[t] + p[t-1]| * fps**2`` (units/s²), and
    - jerk ``|a[t+1] - a[t-1]| * fps / 2`` (central difference of the acceleration vector,
      units/s³),

    and compare frames within ±1 frame of a boundary (boundary frame = round(time * fps))
    with all other frames.

    Parameters
    ----------
    positions : ndarray, shape (n_frames, n_joints, 3)
    fps : float
    boundary_times : array_like, shape (n_boundaries,)
        Bar boundary times in seconds; ones outside the motion are ignored.

    Returns
    -------
    dict
        ``accel_boundary_p50/p95/p99``, ``accel_inside_p50/p95/p99``, ``accel_ratio_p50/p95/p99``
        (boundary / inside), the same for ``jerk_*``, and ``n_boundary_frames``,
        ``n_inside_frames``. A ratio with a zero denominator is 1.0 when the numerator is 0
        too (a still motion) and ``inf`` otherwise.

    Raises
    ------
    ParameterError
        Fewer than 5 frames, no boundary inside the motion, or no frame left inside bars.
    """
    p = _check_positions(positions, fps, min_frames=5)
    b = _check_times(boundary_times, "boundary times")
    n = p.shape[0]
    acc = np.zeros((n, p.shape[1], 3))
    acc[1:-1] = (p[2:] - 2 * p[1:-1] + p[:-2]) * fps ** 2
    jerk = np.zeros_like(acc)
    jerk[2:-2] = (acc[3:-1] - acc[1:-3]) * fps / 2
    acc_m = np.linalg.norm(acc, axis=2).mean(axis=1)
    jerk_m = np.linalg.norm(jerk, axis=2).mean(axis=1)
    valid = np.zeros(n, bool)
    valid[2:-2] = True  # frames where both acceleration and jerk are defined

    bf = np.round(b * fps).astype(int)
    bf = bf[(bf >= 0) & (bf < n)]
    if bf.size == 0:
        raise ParameterError(f"no bar boundary falls inside the motion (0 .. {n / fps:.3f} s)")
    near = np.zeros(n, bool)
    for off in (-1, 0, 1):
        near[np.clip(bf + off, 0, n - 1)] = True
    bmask = near & valid
    imask = ~near & valid
    if not bmask.any():
        raise ParameterError("every bar boundary sits at the motion's first or last 2 frames")
    if not imask.any():
        raise ParameterError("no frame is left inside bars: the boundaries cover the whole motion")
    out: dict = {}
    for name, x in (("accel", acc_m), ("jerk", jerk_m)):
        _percentiles(x[bmask], f"{name}_boundary", out)
        _percentiles(x[imask], f"{name}_inside", out)
        for q in (50, 95, 99):
            out[f"{name}_ratio_p{q}"] = _ratio(out[f"{name}_boundary_p{q}"], out[f"{name}_inside_p{q}"])
    out["n_boundary_frames"] = int(bmask.sum())
    out["n_inside_frames"] = int(imask.sum())
    return out


# ----------------------------------------------------------------------------- feet

def _foot_groups(foot_indices, n_joints: int) -> list[list[int]]:
    groups = []
    for f in foot_indices:
        g = [int(f)] if np.isscalar(f) else [int(i) for i in f]
        if not g:
            raise ParameterError("a foot needs at least one joint index")
        for i in g:
            if not 0 <= i < n_joints:
                raise ParameterError(f"foot joint index {i} out of range 0..{n_joints - 1}")
        groups.append(g)
    if not groups:
        raise ParameterError("foot_indices is empty")
    return groups


def foot_contact(positions, fps: float, foot_indices: Sequence, floor_y: float = 0.0,
                 foot_heights=None, hip_index: int | None = None, below_tol: float = 0.1,
                 contact_height: float = 0.5, vertical_speed_tol: float = 2.0) -> dict:
    """Foot contact quality: feet through the floor and feet sliding while planted.

    Parameters
    ----------
    positions : ndarray, shape (n_frames, n_joints, 3)
        World joint positions, MMD units (1 unit ~ 8 cm), Y up.
    fps : float
    foot_indices : sequence
        One entry per foot: a joint index or a list of joint indices (e.g. ``[ankle, toe]``).
    floor_y : float
        Height of the floor.
    foot_heights : array_like, optional
        For each joint of ``foot_indices`` (flattened in order), its height above the floor
        when the foot stands flat (an ankle sits ~1 unit up, a toe tip ~0). Default 0 for all.
    hip_index : int, optional
        Joint standing in for the centre of mass (MMD: センター or 下半身). Needed for ``pfc``.
    below_tol : float
        A joint is below the floor when lower than its standing height by more than this.
    contact_height : float
        A joint is near the floor when within this of its standing height.
    vertical_speed_tol : float
        ... and planted when, in addition, its vertical speed is below this (units/s).

    Returns
    -------
    dict
        ``below_floor_share``: share of frames where some foot joint is below the floor
        (more than ``below_tol`` under its standing height); ``max_penetration``: the deepest
        such dip (units, >= 0);
        ``planted_share``: share of (frame, foot joint) samples that are planted;
        ``slide_speed_mean`` / ``slide_speed_p95``: horizontal (XZ) speed of planted joints,
        units/s (0.0 when nothing is ever planted — see ``planted_share``);
        ``pfc`` (only with ``hip_index`` and exactly two feet): EDGE's Physical Foot Contact
        score as adapted below.

    Notes
    -----
    EDGE (Tseng et al., CVPR 2023, Sec. 4.1) argues that at any moment either the body is
    airborne (its centre of mass is not pushed upward) or some foot is static, and scores

        PFC = mean_t( |a_t| / max_t |a_t| * v_left(t) * v_right(t) )

    with ``a_t`` the centre-of-mass acceleration whose vertical component is clamped to be
    >= 0 (only an upward push needs a supporting foot) and ``v_side(t)`` the speed of that
    foot (the slower of its joints). Our adaptation: the MMD skeleton has no centre of mass,
    so ``hip_index`` stands in for it (EDGE uses the SMPL pelvis likewise); Y is up; feet are
    the MMD ankle/toe bones; speeds are in MMD units per second (not SMPL metres per frame),
    so the numbers are comparable between gpchoreo runs but not with EDGE's table. Lower is
    better. A motion whose hip never accelerates scores 0.
    """
    p = _check_positions(positions, fps, min_frames=3)
    groups = _foot_groups(foot_indices, p.shape[1])
    flat = [i for g in groups for i in g]
    h = np.zeros(len(flat)) if foot_heights is None else np.asarray(foot_heights, float).reshape(-1)
    if h.size != len(flat):
        raise ParameterError(f"foot_heights needs {len(flat)} values (one per foot joint), got {h.size}")
    # height above each joint's standing height
    rel = p[:, flat, 1] - floor_y - h[None, :]  # (n, n_foot_joints)
    below = rel < -below_tol
    out: dict = {
        "below_floor_share": float(below.any(axis=1).mean()),
        "max_penetration": float(max(0.0, -rel.min())) if below.any() else 0.0,
    }
    vel = np.gradient(p[:, flat], axis=0) * fps  # (n, j, 3)
    planted = (np.abs(rel) < contact_height) & (np.abs(vel[..., 1]) < vertical_speed_tol)
    hspeed = np.linalg.norm(vel[..., [0, 2]], axis=-1)
    out["planted_share"] = float(planted.mean())
    if planted.any():
        out["slide_speed_mean"] = float(hspeed[planted].mean())
        out["slide_speed_p95"] = float(np.percentile(hspeed[planted], 95))
    else:
        out["slide_speed_mean"] = 0.0
        out["slide_speed_p95"] = 0.0

    if hip_index is not None:
        if len(groups) != 2:
            raise ParameterError(f"PFC needs exactly two feet, got {len(groups)}")
        if not 0 <= hip_index < p.shape[1]:
            raise ParameterError(f"hip_index {hip_index} out of range 0..{p.shape[1] - 1}")
        hip = p[:, hip_index]
        a = (hip[2:] - 2 * hip[1:-1] + hip[:-2]) * fps ** 2  # at frames 1..n-2
        a[:, 1] = np.maximum(a[:, 1], 0.0)
        am = np.linalg.norm(a, axis=1)
        speed = np.linalg.norm(np.gradient(p, axis=0) * fps, axis=2)[1:-1]  # (n-2, J)
        v = [speed[:, g].min(axis=1) for g in groups]
        if am.max() <= 0:
            out["pfc"] = 0.0
        else:
            out["pfc"] = float(np.mean(am / am.max() * v[0] * v[1]))
    return out


# ----------------------------------------------------------------------------- energy

def motion_energy(positions, fps: float) -> float:
    """Mean joint speed over frames and joints, units per second (0.0 for a still motion)."""
    return float(mean_joint_speed(positions, fps).mean())
