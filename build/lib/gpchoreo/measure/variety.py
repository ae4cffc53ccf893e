"""Variety metrics of a dance's bars on world joint positions: diversity, Fréchet distance of kinetic features,
near copies, pose and kinetic variety.

The inputs and the errors are as in :mod:`.motion_metrics`: world joint positions ``(n_frames, n_joints, 3)``
(MMD units, Y up), ``fps`` and times in seconds; no silent NaN (an undefined metric raises
:class:`~gpchoreo.errors.ParameterError`).

References
----------
- Li Siyao et al., "Bailando: 3D Dance Generation by Actor-Critic GPT with Choreographic
  Memory", CVPR 2022 (FID_k on kinetic features).
- Li, Yang, Ross, Kanazawa, "AI Choreographer: Music Conditioned 3D Dance Generation with
  AIST++", ICCV 2021 (kinetic features).
- Onuma, Faloutsos, Hodgins, "FMDistance: A fast and effective distance function for motion
  capture data", Eurographics 2008 (the kinetic features AIST++ builds on).
- Dowson & Landau, "The Fréchet distance between multivariate normal distributions", 1982.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import pdist

from ..errors import ParameterError
from .motion_metrics import _check_positions

# ----------------------------------------------------------------------------- diversity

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
