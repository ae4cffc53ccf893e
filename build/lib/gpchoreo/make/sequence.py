"""Choosing one cluster per bar: connectivity costs, real-dance transitions, pins and variety.

The sequence is drawn from a Markov chain over states (cluster, run length) by forward
filtering / backward sampling, so that pinned bars are honoured exactly and the rest of the
sequence adapts around them. ``variety`` is a temperature: near 0 the best-connected sequence
wins (max-product), larger values sample more freely. A run of the same cluster is capped at
``max_repeat`` bars unless the user pins it.
"""

from __future__ import annotations

import numpy as np
from scipy.special import logsumexp

from ..body import pose_ops
from ..errors import ParameterError


def join_costs(render, n_clusters: int, scale: np.ndarray, quat_groups: np.ndarray | None = None,
               blend_fraction: float = 0.25, n_samples: int = 8) -> np.ndarray:
    """Cost of following cluster i with cluster j, shape (K, K).

    The join blends bar i's move into bar j's over the last beat of the bar, so the cost is how
    far apart the two are during that beat: move i at phases in [1 - f, 1) against move j leading
    into its own downbeat (phases - 1), as the mean squared difference of their scaled poses.
    Each bone's quaternion of move j is first put on move i's hemisphere (q and -q are one
    rotation), and all quaternion components share one pooled scale, so a foot turned half
    around costs what such a turn deserves whatever the sign conventions of the two dances.
    Normalised so that the median off-diagonal cost is 1.

    Parameters
    ----------
    render : callable
        ``render(k, phases) -> (m, d)`` poses of cluster k (:meth:`Style.renderer`).
    n_clusters : int
    scale : ndarray, shape (d,)
        Per-dimension scale (the style's ``feature_scale``).
    quat_groups : ndarray of int, shape (n_bones, 4), optional
        Columns of each quaternion (:func:`gpchoreo.body.pose_ops.quat_groups`).
    blend_fraction : float
        Share of the bar that is blended (1 / beats per bar).
    n_samples : int
        Phases sampled across the blended beat.
    """
    K = n_clusters
    ph = 1.0 - blend_fraction + blend_fraction * (np.arange(n_samples) + 0.5) / n_samples
    ends = np.stack([render(k, ph) for k in range(K)])            # (K, w, d) move i in its last beat
    leads = np.stack([render(k, ph - 1.0) for k in range(K)])     # (K, w, d) move j leading into beat 1
    d = ends.shape[-1]
    g = np.asarray(quat_groups if quat_groups is not None else np.zeros((0, 4), int), dtype=np.int64)
    sc = pose_ops.pooled_scale(scale, g)
    a = ends[:, None, :, :] / sc                                   # (K, 1, w, d)
    b = np.broadcast_to(leads[None, :, :, :] / sc, (K, K, n_samples, d)).copy()
    if len(g):
        qa = ends[:, None][..., g]                                 # (K, 1, w, nb, 4)
        qb = leads[None, :][..., g]                                # (1, K, w, nb, 4)
        sign = np.where(np.sum(qa * qb, axis=(-1, 2), keepdims=True) < 0, -1.0, 1.0)   # (K, K, 1, nb, 1)
        b[..., g] = np.broadcast_to(qb * sign / sc[g], (K, K, n_samples) + g.shape)
    cost = np.mean((a - b) ** 2, axis=(2, 3))
    off = cost[~np.eye(K, dtype=bool)]
    med = float(np.median(off)) if off.size else 1.0
    return cost / (med if med > 0 else 1.0)


def transition_log_prob(counts: np.ndarray, alpha: float = 0.5) -> np.ndarray:
    """Smoothed log P(j | i) from counts of real bar-to-bar transitions, shape (K, K)."""
    K = counts.shape[0]
    sm = counts + alpha
    return np.log(sm / sm.sum(axis=1, keepdims=True)) + np.log(K)  # 0 where transitions are uniform


def choose_sequence(n_bars: int, cost: np.ndarray, log_trans: np.ndarray, rng: np.random.Generator,
                    variety: float = 1.0, pins: dict | None = None, max_repeat: int = 2,
                    evidence_weight: float = 0.5, eligible: np.ndarray | None = None) -> np.ndarray:
    """One cluster per bar.

    Parameters
    ----------
    n_bars : int
    cost : ndarray, shape (K, K)
        Join costs (:func:`join_costs`); lower is better.
    log_trans : ndarray, shape (K, K)
        Log transition evidence from real dances (:func:`transition_log_prob`).
    rng : numpy.random.Generator
        The only source of randomness (the first cluster and the sampling).
    variety : float
        Temperature >= 0. 0 picks the best-scoring sequence after a random first cluster.
    pins : dict of int -> int, optional
        Bar index -> cluster that must be used there.
    max_repeat : int
        Longest run of one cluster unless pinned.
    evidence_weight : float
        Weight of the real-dance transition evidence against the join cost.
    eligible : ndarray of bool, shape (K,), optional
        Clusters that may be chosen automatically (pins may use any cluster).

    Returns
    -------
    ndarray of int, shape (n_bars,)
    """
    K = cost.shape[0]
    pins = dict(pins or {})
    for b, c in pins.items():
        if not 0 <= b < n_bars:
            raise ParameterError(f"pin for bar {b}: the song has bars 0..{n_bars - 1}")
        if not 0 <= c < K:
            raise ParameterError(f"pin {b}={c}: the style has clusters 0..{K - 1}")
    if n_bars <= 0:
        return np.zeros(0, dtype=np.int64)
    if variety < 0:
        raise ParameterError(f"variety must be >= 0, got {variety}")
    R = max(1, int(max_repeat)) if K > 1 else 1
    S = -cost + evidence_weight * log_trans         # (K, K) score of i -> j
    temp = max(variety, 1e-3)
    n_states = K * R                                # state s = k * R + (r - 1)
    ks = np.repeat(np.arange(K), R)
    rs = np.tile(np.arange(1, R + 1), K)
    neg = -np.inf
    # A[s, s']: switch to another cluster with run 1, or stay with run + 1 (or stay at R when pinned).
    A = np.full((n_states, n_states), neg)
    for s in range(n_states):
        k, r = ks[s], rs[s]
        for j in range(K):
            if j != k:
                A[s, j * R] = S[k, j] / temp
        if r < R:
            A[s, k * R + r] = S[k, k] / temp
        elif K == 1:
            A[s, s] = 0.0
    A_pinned_stay = np.full(n_states, neg)           # extra move allowed into a pinned bar: stay at R
    for k in range(K):
        A_pinned_stay[k * R + R - 1] = S[k, k] / temp

    free = np.zeros(n_states)
    if eligible is not None:
        eligible = np.asarray(eligible, dtype=bool)
        if not eligible.any():
            raise ParameterError("the style has no cluster eligible for automatic choice")
        free[~eligible[ks]] = neg

    def allowed(t: int) -> np.ndarray:
        if t in pins:
            m = np.zeros(n_states)
            m[ks != pins[t]] = neg
            return m
        return free

    def trans(t_next: int) -> np.ndarray:
        if t_next in pins and K > 1:
            At = A.copy()
            k = pins[t_next]
            s = k * R + R - 1
            At[s, s] = A_pinned_stay[s]
            return At
        return A

    reduce = (lambda x, axis: np.max(x, axis=axis)) if variety == 0 else logsumexp
    logb = np.zeros((n_bars, n_states))
    logb[-1] = allowed(n_bars - 1)
    for t in range(n_bars - 2, -1, -1):
        logb[t] = allowed(t) + reduce(trans(t + 1) + logb[t + 1][None, :], axis=1)
    # The first bar's cluster is chosen at random (seeded) among those that can start a valid sequence.
    first = np.where(rs == 1, 0.0, neg) + logb[0]
    states = np.empty(n_bars, dtype=np.int64)
    states[0] = _sample(first if variety > 0 else np.where(np.isfinite(first), 0.0, neg), rng)
    for t in range(1, n_bars):
        w = trans(t)[states[t - 1]] + logb[t]
        states[t] = _sample(w, rng) if variety > 0 else int(np.argmax(w))
    return ks[states]


def _sample(logw: np.ndarray, rng: np.random.Generator) -> int:
    finite = np.isfinite(logw)
    if not finite.any():
        raise ParameterError("no cluster sequence satisfies the pins and the repeat limit")
    p = np.exp(logw - logw[finite].max())
    p[~finite] = 0.0
    return int(rng.choice(len(p), p=p / p.sum()))
