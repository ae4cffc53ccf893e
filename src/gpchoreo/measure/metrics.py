"""Dance quality metrics on world joint positions.

Every function takes world joint positions ``positions`` of shape ``(n_frames, n_joints, 3)``
(MMD units, Y up; e.g. from :func:`gpchoreo.body.skeleton.forward_kinematics`), the frame rate
``fps`` and, where needed, times in seconds. None of them returns a silent NaN: inputs that
leave a metric undefined raise :class:`~gpchoreo.errors.ParameterError` or
:class:`~gpchoreo.errors.NoBeatError` with a message saying what is missing; degenerate but
meaningful cases (a motion that never moves) get a documented value.

References
----------
- Li Siyao et al., "Bailando: 3D Dance Generation by Actor-Critic GPT with Choreographic
  Memory", CVPR 2022 (Beat Align Score, FID_k on kinetic features).
- Li, Yang, Ross, Kanazawa, "AI Choreographer: Music Conditioned 3D Dance Generation with
  AIST++", ICCV 2021 (FACT; kinetic features; the other Beat Align Score variant).
- Tseng, Castellon, Liu, "EDGE: Editable Dance Generation From Music", CVPR 2023
  (Physical Foot Contact score).
- Onuma, Faloutsos, Hodgins, "FMDistance: A fast and effective distance function for motion
  capture data", Eurographics 2008 (the kinetic features AIST++ builds on).
- Dowson & Landau, "The Fréchet distance between multivariate normal distributions", 1982.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.distance import pdist

from ..errors import NoBeatError, ParameterError

#: Beat Align Score of the AIST++ ground-truth dances, Bailando variant (Bailando, Table 1).
AISTPP_GT_BEAT_ALIGN = 0.2374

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


def local_minima(signal: np.ndarray) -> np.ndarray:
    """Indices of the local minima of a 1-D signal, as floats.

    A sample lower than both neighbours is a minimum. A flat run of equal samples (equal
    to 1e-10 of the signal's range) lower than the samples on both sides (a held pose)
    counts once, at the run's centre (which can be a half index). The two ends never count, as in ``scipy.signal.argrelextrema``.
    """
    s = np.asarray(signal, dtype=np.float64)
    if s.size < 3:
        return np.zeros(0)
    # values equal up to rounding noise (1e-10 of the range) are ties, or a symmetric
    # minimum between two samples would land on either side of its centre by chance
    scale = np.max(np.abs(s))
    if scale > 0:
        s = np.round(s / scale * 1e10)
    # collapse runs of equal values, then find strict minima among the runs
    change = np.flatnonzero(np.diff(s) != 0) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [s.size]]) - 1
    v = s[starts]
    if v.size < 3:
        return np.zeros(0)
    is_min = (v[1:-1] < v[:-2]) & (v[1:-1] < v[2:])
    k = np.flatnonzero(is_min) + 1
    return (starts[k] + ends[k]) / 2.0


def _parabolic(s: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Sub-sample position of minima by fitting a parabola through 3 samples."""
    out = idx.astype(np.float64).copy()
    whole = (idx == np.round(idx)) & (idx >= 1) & (idx <= s.size - 2)
    i = idx[whole].astype(int)
    a, b, c = s[i - 1], s[i], s[i + 1]
    den = a - 2 * b + c
    off = np.where(den > 0, 0.5 * (a - c) / np.where(den > 0, den, 1.0), 0.0)
    out[whole] = i + np.clip(off, -0.5, 0.5)
    return out


def smoothed_speed(positions, fps: float, sigma_frames: float | None = None) -> np.ndarray:
    """Mean joint speed smoothed by a Gaussian, shape (n_frames - 1,), units per second.

    ``sigma_frames`` defaults to ``fps / 12`` (5 frames at 60 fps, as in Bailando's
    evaluation; 2.5 frames at 30 fps). Sample ``i`` sits at time ``(i + 0.5) / fps``.
    """
    speed = mean_joint_speed(positions, fps)
    if sigma_frames is None:
        sigma_frames = fps / 12.0
    if sigma_frames < 0:
        raise ParameterError(f"sigma_frames must be >= 0, got {sigma_frames}")
    return gaussian_filter1d(speed, sigma_frames) if sigma_frames > 0 else speed


# ----------------------------------------------------------------------------- beats

def kinematic_beats(positions, fps: float, sigma_frames: float | None = None,
                    refine: bool = False) -> np.ndarray:
    """Kinematic beats: times of the local minima of the smoothed mean joint speed.

    Definition (Bailando, CVPR 2022, and AIST++/FACT, ICCV 2021): the speed of every joint
    between consecutive frames, averaged over joints, smoothed with a Gaussian of
    ``sigma_frames`` frames; each local minimum is a kinematic beat (the dancer "hits" a beat
    by stopping). Held poses (flat minima) count once at their centre. A motion that never
    moves (peak speed below :data:`STILL_SPEED`) has no kinematic beats.

    Parameters
    ----------
    positions : ndarray, shape (n_frames, n_joints, 3)
        World joint positions, MMD units.
    fps : float
        Frames per second.
    sigma_frames : float, optional
        Gaussian smoothing width in frames; default ``fps / 12`` (5 frames at 60 fps).
    refine : bool
        Place each minimum between samples by a parabola through its neighbours (sub-frame
        times). The reference metric does not; :mod:`gpchoreo.music.motion_beats` does.

    Returns
    -------
    times : ndarray, shape (n_beats,)
        Seconds from frame 0, increasing; may be empty.
    """
    s = smoothed_speed(positions, fps, sigma_frames)
    if s.size == 0 or s.max() < STILL_SPEED:
        return np.zeros(0)
    idx = local_minima(s)
    if refine:
        idx = _parabolic(s, idx)
    return (idx + 0.5) / fps


def _nearest_distance(from_times: np.ndarray, to_times: np.ndarray) -> np.ndarray:
    """For each of ``from_times`` the distance to the nearest of (sorted) ``to_times``."""
    j = np.searchsorted(to_times, from_times)
    left = to_times[np.clip(j - 1, 0, to_times.size - 1)]
    right = to_times[np.clip(j, 0, to_times.size - 1)]
    return np.minimum(np.abs(from_times - left), np.abs(from_times - right))


def beat_align_score(music_beats, kinematic_beats, sigma: float = 0.05) -> float:
    """Beat Align Score, Bailando variant: how well music beats are hit by the dance.

    Definition (Li Siyao et al., "Bailando", CVPR 2022, Eq. in Sec. 5): for every music beat,
    ``exp(-d**2 / (2 * sigma**2))`` with ``d`` the distance to the nearest kinematic beat;
    averaged over music beats. ``sigma`` = 3 frames at 60 fps = 0.05 s. The AIST++ ground
    truth dances score :data:`AISTPP_GT_BEAT_ALIGN` = 0.2374 (Bailando, Table 1). Only
    compare scores computed with the same beat extraction and smoothing.

    Parameters
    ----------
    music_beats : array_like, shape (n_music,)
        Music beat times, seconds (restrict them to the motion's span beforehand).
    kinematic_beats : array_like, shape (n_kin,)
        Kinematic beat times, seconds (see :func:`kinematic_beats`).
    sigma : float
        Tolerance in seconds.

    Returns
    -------
    float in [0, 1]. A dance with no kinematic beats (it never stops moving or never moves)
    scores 0.0: no music beat is hit.

    Raises
    ------
    NoBeatError
        When ``music_beats`` is empty.
    """
    if not sigma > 0:
        raise ParameterError(f"sigma must be positive, got {sigma}")
    m = _check_times(music_beats, "music beats")
    k = _check_times(kinematic_beats, "kinematic beats")
    if m.size == 0:
        raise NoBeatError("beat align score needs music beats, got none")
    if k.size == 0:
        return 0.0
    d = _nearest_distance(m, k)
    return float(np.mean(np.exp(-d ** 2 / (2 * sigma ** 2))))


def beat_align_score_fact(music_beats, kinematic_beats, sigma: float = 0.05) -> float:
    """Beat Align Score, FACT/AIST++ variant: how many of the dance's beats sit on music beats.

    Definition (Li et al., "AI Choreographer", ICCV 2021, Sec. 5.1): the same Gaussian of the
    distance as :func:`beat_align_score`, but from each *kinematic* beat to its nearest
    music beat, averaged over kinematic beats. Papers mix the two variants; say which one.

    Raises
    ------
    NoBeatError
        When either list is empty (the mean over kinematic beats is then undefined).
    """
    if not sigma > 0:
        raise ParameterError(f"sigma must be positive, got {sigma}")
    m = _check_times(music_beats, "music beats")
    k = _check_times(kinematic_beats, "kinematic beats")
    if m.size == 0:
        raise NoBeatError("beat align score needs music beats, got none")
    if k.size == 0:
        raise NoBeatError("the motion has no kinematic beats (it never pauses or never moves)")
    d = _nearest_distance(k, m)
    return float(np.mean(np.exp(-d ** 2 / (2 * sigma ** 2))))


def beat_lag(music_beats, kinematic_beats, fps: float, period: float | None = None,
             sigma: float = 0.05) -> tuple[int, float]:
    """How early or late a dance hits the music's beats: the best whole-frame shift and its score.

    Every shift ``s`` of the music beats by whole frames within half a beat (``|s| / fps <=
    period / 2``) is scored with :func:`beat_align_score` of ``music_beats + s / fps`` against
    ``kinematic_beats``; the shift with the highest score is the lag (ties go to the smallest
    ``|s|``, then to the negative one). **Negative lag = the dance hits before the music** (its
    kinematic beats come ``-lag`` frames ahead of the beats); positive = after. A dance on the beat
    has lag 0 and its best score equals the plain Beat Align Score.

    Parameters
    ----------
    music_beats : array_like, shape (n_music,)
        Music beat times, seconds (in motion time, restricted to the motion's span).
    kinematic_beats : array_like, shape (n_kin,)
        Kinematic beat times, seconds (:func:`kinematic_beats`).
    fps : float
        Frame rate: the lag is searched in steps of ``1 / fps``.
    period : float, optional
        Beat period in seconds; default the median interval of ``music_beats``.
    sigma : float
        Tolerance of the Beat Align Score, seconds.

    Returns
    -------
    lag : int
        Frames; 0 when the dance has no kinematic beats.
    best : float
        Beat Align Score at that lag, in [0, 1].

    Raises
    ------
    NoBeatError
        No music beats, or a single one and no ``period``.
    """
    if not (np.isfinite(fps) and fps > 0):
        raise ParameterError(f"fps must be positive, got {fps}")
    m = _check_times(music_beats, "music beats")
    k = _check_times(kinematic_beats, "kinematic beats")
    if m.size == 0:
        raise NoBeatError("the beat lag needs music beats, got none")
    if period is None:
        if m.size < 2:
            raise NoBeatError("the beat lag needs two music beats (or the beat period), got one")
        period = float(np.median(np.diff(m)))
    if not (np.isfinite(period) and period > 0):
        raise ParameterError(f"the beat period must be positive, got {period}")
    if k.size == 0:
        return 0, 0.0
    half = int(np.floor(period * fps / 2 + 1e-9))
    shifts = np.arange(-half, half + 1)
    # smallest |s| first, negative before positive: argmax keeps the first of equal scores
    shifts = shifts[np.lexsort((shifts, np.abs(shifts)))]
    scores = np.array([np.mean(np.exp(-_nearest_distance(m + s / fps, k) ** 2 / (2 * sigma ** 2)))
                       for s in shifts])
    i = int(np.argmax(scores))
    return int(shifts[i]), float(scores[i])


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


# ----------------------------------------------------------------------------- energy, diversity

def motion_energy(positions, fps: float) -> float:
    """Mean joint speed over frames and joints, units per second (0.0 for a still motion)."""
    return float(mean_joint_speed(positions, fps).mean())


def diversity(bar_features) -> float:
    """Mean pairwise Euclidean distance between bar feature vectors.

    As Bailando's / FACT's "Div_k" (average distance between generated samples in kinetic
    feature space), applied to the bars of one dance or a set of dances.

    Parameters
    ----------
    bar_features : array_like, shape (n_bars, D)

    Raises
    ------
    ParameterError
        Fewer than two bars.
    """
    x = np.asarray(bar_features, dtype=np.float64)
    if x.ndim != 2:
        raise ParameterError(f"bar_features must have shape (n_bars, D), got {x.shape}")
    if x.shape[0] < 2:
        raise ParameterError(f"diversity needs at least 2 bars, got {x.shape[0]}")
    if not np.all(np.isfinite(x)):
        raise ParameterError("bar_features contain NaN or infinite values")
    return float(pdist(x).mean())


def distinct_count(labels) -> int:
    """Number of distinct labels (e.g. clusters used by a generated dance)."""
    return int(np.unique(np.asarray(labels).reshape(-1)).size)


# ----------------------------------------------------------------------------- distributions

def _sqrtm_psd(s: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eigh((s + s.T) / 2)
    return (v * np.sqrt(np.clip(w, 0, None))) @ v.T


def frechet_distance(feats_a, feats_b, standardize: bool = False) -> float:
    """Fréchet distance between Gaussians fitted to two feature sets.

    Definition (Dowson & Landau 1982; used as FID_k/FID_g by AIST++ and Bailando):

        d² = |mu_a - mu_b|² + tr(S_a + S_b - 2 (S_a^½ S_b S_a^½)^½)

    with ``mu`` the means and ``S`` the (unbiased) covariances. The trace term is computed
    from the symmetric matrix ``S_a^½ S_b S_a^½`` (same eigenvalues as ``S_a S_b``), which stays
    real and stable for singular covariances. Returns ``d²`` (the quantity papers report
    as FID), >= 0. With few samples per set (n < D) the estimate is strongly biased; compare
    only figures computed with the same set sizes.

    Parameters
    ----------
    feats_a : array_like, shape (n, D)
    feats_b : array_like, shape (m, D)
    standardize : bool
        First scale every feature by the mean and standard deviation of both sets pooled
        (Bailando's evaluation does this), so that no feature dominates by its units.

    Raises
    ------
    ParameterError
        Shapes differ, fewer than 2 samples in a set, or non-finite values.
    """
    a = np.asarray(feats_a, dtype=np.float64)
    b = np.asarray(feats_b, dtype=np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ParameterError(f"feature sets must be (n, D) and (m, D), got {a.shape} and {b.shape}")
    if a.shape[0] < 2 or b.shape[0] < 2:
        raise ParameterError(f"each feature set needs at least 2 samples, got {a.shape[0]} and {b.shape[0]}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ParameterError("features contain NaN or infinite values")
    if standardize:
        pooled = np.concatenate([a, b])
        mu, sd = pooled.mean(axis=0), pooled.std(axis=0)
        sd = np.where(sd > 0, sd, 1.0)  # a constant feature carries no information
        a, b = (a - mu) / sd, (b - mu) / sd
    return frechet_gaussians(a.mean(axis=0), np.cov(a, rowvar=False),
                             b.mean(axis=0), np.cov(b, rowvar=False))


def frechet_gaussians(mu_a, cov_a, mu_b, cov_b) -> float:
    """Squared Fréchet distance between N(mu_a, cov_a) and N(mu_b, cov_b).

    ``|mu_a - mu_b|² + tr(S_a + S_b - 2 (S_a^½ S_b S_a^½)^½)``; shapes (D,) and (D, D).
    See :func:`frechet_distance`.
    """
    mu_a = np.atleast_1d(np.asarray(mu_a, dtype=np.float64))
    mu_b = np.atleast_1d(np.asarray(mu_b, dtype=np.float64))
    sa = np.atleast_2d(np.asarray(cov_a, dtype=np.float64))
    sb = np.atleast_2d(np.asarray(cov_b, dtype=np.float64))
    d = mu_a.size
    if mu_b.shape != (d,) or sa.shape != (d, d) or sb.shape != (d, d):
        raise ParameterError(f"Gaussian shapes do not match: {mu_a.shape}, {sa.shape}, {mu_b.shape}, {sb.shape}")
    ra = _sqrtm_psd(sa)
    w = np.linalg.eigvalsh((ra @ sb @ ra + (ra @ sb @ ra).T) / 2)
    tr_cross = np.sqrt(np.clip(w, 0, None)).sum()
    d2 = float(np.sum((mu_a - mu_b) ** 2) + np.trace(sa) + np.trace(sb) - 2 * tr_cross)
    return max(d2, 0.0)


def kinetic_bar_features(positions, fps: float, bars) -> np.ndarray:
    """Per-bar kinetic features, in the spirit of AIST++'s kinetic features.

    AIST++ (after Onuma et al. 2008) describes a clip by, per joint, its average kinetic
    energy (horizontal and vertical parts) and its energy expenditure. We compute, over the
    frames of each bar (``start <= t < end``), per joint ``j``:

    - mean horizontal velocity energy ``½ |v_xz|²`` (units²/s²),
    - mean vertical velocity energy ``½ v_y²`` (units²/s²),
    - mean acceleration magnitude ``|a|`` (units/s², a stand-in for energy expenditure),

    followed by two whole-body values: the mean joint speed (units/s) and the mean joint
    acceleration magnitude (units/s²). Velocities and accelerations are central differences
    over the whole motion (so a bar's first frame uses its neighbour across the bar line).

    Parameters
    ----------
    positions : ndarray, shape (n_frames, n_joints, 3)
    fps : float
    bars : array_like, shape (n_bars, 2)
        Bar start and end times, seconds.

    Returns
    -------
    features : ndarray, shape (n_bars, 3 * n_joints + 2)
        Columns ordered ``[hor_0 .. hor_J-1, ver_0 .. ver_J-1, acc_0 .. acc_J-1, speed, accel]``.

    Raises
    ------
    ParameterError
        A bar with fewer than 2 frames inside the motion.
    """
    p = _check_positions(positions, fps, min_frames=3)
    bars = np.asarray(bars, dtype=np.float64)
    if bars.ndim != 2 or bars.shape[1] != 2:
        raise ParameterError(f"bars must have shape (n_bars, 2), got {bars.shape}")
    if bars.shape[0] == 0:
        raise ParameterError("no bars given")
    vel = np.gradient(p, axis=0) * fps
    acc = np.gradient(vel, axis=0) * fps
    hor = 0.5 * (vel[..., 0] ** 2 + vel[..., 2] ** 2)
    ver = 0.5 * vel[..., 1] ** 2
    spd = np.linalg.norm(vel, axis=2)
    am = np.linalg.norm(acc, axis=2)
    t = np.arange(p.shape[0]) / fps
    out = np.empty((bars.shape[0], 3 * p.shape[1] + 2))
    for k, (s, e) in enumerate(bars):
        m = (t >= s - 1e-9) & (t < e - 1e-9)
        if m.sum() < 2:
            raise ParameterError(f"bar {k} ({s:.3f}-{e:.3f} s) has fewer than 2 frames of the motion "
                                 f"(0 .. {p.shape[0] / fps:.3f} s)")
        out[k] = np.concatenate([hor[m].mean(0), ver[m].mean(0), am[m].mean(0),
                                 [spd[m].mean(), am[m].mean()]])
    return out


# ----------------------------------------------------------------------------- variety between bars

#: Two bars closer than this (MMD units, RMS over samples, joints and axes) count as near copies.
NEAR_COPY_RMS = 0.3
#: Samples per bar on which bar trajectories are compared.
BAR_SAMPLES = 32


def bar_trajectories(positions, fps: float, bars, hip_index: int | None = 0,
                     n_samples: int = BAR_SAMPLES) -> np.ndarray:
    """Each bar's joint trajectory from downbeat to downbeat, resampled to ``n_samples`` phases.

    A bar ``[s, e)`` is sampled at times ``s + (e - s) i / n_samples``, i = 0 .. n_samples - 1,
    by linear interpolation between frames. The horizontal (X, Z) coordinates of every joint are
    taken relative to the mean horizontal position of the joint ``hip_index`` over the bar, so the
    same move danced a step to the left is the same trajectory; heights stay absolute (a crouch
    is not a jump).

    Parameters
    ----------
    positions : ndarray, shape (n_frames, n_joints, 3)
        World joint positions, MMD units; frame f at time f / fps.
    fps : float
    bars : array_like, shape (n_bars, 2)
        Bar start and end times, seconds, inside the positions' span.
    hip_index : int or None
        Joint whose mean X/Z is removed per bar (None: keep absolute positions).
    n_samples : int

    Returns
    -------
    ndarray, shape (n_bars, n_samples, n_joints, 3)
    """
    p = _check_positions(positions, fps)
    bars = np.asarray(bars, dtype=np.float64).reshape(-1, 2)
    t_last = (p.shape[0] - 1) / fps
    if len(bars) and (bars.min() < -1e-9 or bars[:, 0].max() > t_last + 1e-9):
        raise ParameterError(f"bars must lie inside the motion's 0 .. {t_last:.3f} s")
    frac = np.arange(n_samples) / n_samples
    t = bars[:, :1] + (bars[:, 1:] - bars[:, :1]) * frac[None, :]          # (n_bars, n_samples)
    f = np.clip(t * fps, 0.0, p.shape[0] - 1.0)
    i0 = np.minimum(np.floor(f).astype(np.int64), p.shape[0] - 2)
    w = (f - i0)[..., None, None]
    traj = (1.0 - w) * p[i0] + w * p[i0 + 1]                                 # (n_bars, n_samples, J, 3)
    if hip_index is not None:
        centre = traj[:, :, hip_index, :].mean(axis=1)                      # (n_bars, 3)
        traj[..., 0] -= centre[:, None, None, 0]
        traj[..., 2] -= centre[:, None, None, 2]
    return traj


def bar_distances(trajectories) -> np.ndarray:
    """RMS distance between every two bar trajectories, shape (n_bars, n_bars), MMD units.

    ``D[a, b] = sqrt(mean over samples, joints and axes of (traj[a] - traj[b])²)``.
    """
    x = np.asarray(trajectories, dtype=np.float64)
    flat = x.reshape(x.shape[0], -1)
    sq = np.sum(flat ** 2, axis=1)
    d2 = (sq[:, None] + sq[None, :] - 2.0 * flat @ flat.T) / max(1, flat.shape[1])
    d = np.sqrt(np.clip(d2, 0.0, None))
    np.fill_diagonal(d, 0.0)
    return d


def near_copy_share(trajectories, threshold: float = NEAR_COPY_RMS) -> float:
    """Share of bars that are a near copy of some other bar of the same dance.

    A bar is a near copy when its RMS distance (:func:`bar_distances`) to at least one other
    bar is below ``threshold`` (default 0.3 MMD units, about 2.4 cm). Real dances repeat moves
    (a chorus), but rarely this exactly; a generator that plays one curve per cluster scores high.

    Parameters
    ----------
    trajectories : ndarray, shape (n_bars, n_samples, n_joints, 3)
        From :func:`bar_trajectories`; at least 2 bars.
    """
    d = bar_distances(trajectories)
    if d.shape[0] < 2:
        raise ParameterError(f"near copies need at least 2 bars, got {d.shape[0]}")
    np.fill_diagonal(d, np.inf)
    return float(np.mean(d.min(axis=1) < threshold))


def pose_variety(trajectories) -> float:
    """Mean RMS distance (:func:`bar_distances`) over all pairs of distinct bars, MMD units."""
    d = bar_distances(trajectories)
    n = d.shape[0]
    if n < 2:
        raise ParameterError(f"pose variety needs at least 2 bars, got {n}")
    return float(d[np.triu_indices(n, 1)].mean())


def kinetic_variety(positions, fps: float, bars) -> float:
    """Mean distance between the bars' per-joint mean speeds, units/s.

    Each bar ``[s, e)`` is described by the mean speed of every joint over its frames
    (n_joints values, units/s; frame-to-frame differences); the figure is the mean over all pairs of
    bars of the RMS over joints of the difference of these vectors. A dance that plays fast and
    slow moves, or moves its arms in one bar and its legs in the next, scores high.

    Parameters
    ----------
    positions : ndarray, shape (n_frames, n_joints, 3)
    fps : float
    bars : array_like, shape (n_bars, 2)
        Seconds; at least 2 bars, each with at least 2 frames.
    """
    p = _check_positions(positions, fps)
    bars = np.asarray(bars, dtype=np.float64).reshape(-1, 2)
    if bars.shape[0] < 2:
        raise ParameterError(f"kinetic variety needs at least 2 bars, got {bars.shape[0]}")
    speed = np.linalg.norm(np.diff(p, axis=0), axis=2) * fps               # (n_frames - 1, J), at (i + ½) / fps
    t = (np.arange(speed.shape[0]) + 0.5) / fps
    vecs = np.empty((bars.shape[0], p.shape[1]))
    for k, (s, e) in enumerate(bars):
        m = (t >= s) & (t < e)
        if m.sum() < 1:
            raise ParameterError(f"bar {k} ({s:.3f}-{e:.3f} s) has fewer than 2 frames of the motion")
        vecs[k] = speed[m].mean(axis=0)
    return float(np.mean(pdist(vecs) / np.sqrt(p.shape[1])))
