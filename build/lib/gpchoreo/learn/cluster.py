"""X-means: k-means whose number of clusters is chosen by the BIC, as in Fukayama & Goto (2014).

The paper: start from one cluster (the mean of all models), split the cluster with the maximum variance,
keep splitting until the BIC (Eq. 4) starts to increase. Here, exactly:

* **Model.** Spherical Gaussian clusters, each with its own variance ``σ_k² = SSE_k / (n_k D)`` (maximum
  likelihood) and mixing weight ``n_k / N``. ``L_k`` of Eq. 4 is then

      L_k = n_k log(n_k / N) − (n_k D / 2) (log(2π σ_k²) + 1).

  ``covariance="shared"`` uses one variance for all clusters instead (Pelleg & Moore's X-means model,
  ``σ̂² = SSE / (N D)``); on mixtures whose clusters differ in spread it splits wide clusters into pieces,
  so it is not the default.
* **BIC** (Eq. 4, lower is better): ``−2 Σ_k L_k + p log N``. Free parameters: per cluster its D mean
  coordinates, its variance and its weight, less one weight (they sum to one): ``p = K (D + 2) − 1``,
  i.e. Eq. 4's ``K d`` with ``d = D + 2`` up to the constant −1. Shared variance: ``p = K (D + 1)``
  (K means, K − 1 weights, one variance).
* **Which cluster to split.** The one with the largest total within-cluster sum of squares (SSE), i.e.
  the one whose variance costs the likelihood most. It is split by 2-means inside it (k-means++ seeding,
  ``n_init`` starts, the lowest SSE kept). A split is accepted if the BIC of the whole partition drops and
  both halves have at least ``min_cluster_size`` points.
* **When to stop.** With ``strict=True`` at the first split that does not lower the BIC (the paper's
  words). By default a rejected cluster is marked final and the next-widest cluster is tried, and the
  search stops when no cluster's split lowers the BIC: a compact but populous cluster that is widest
  by SSE would otherwise stop the search while a merged pair of clusters is still waiting.
* **Refinement.** With ``refine=True`` (default) a final k-means over all points from the found centres,
  kept if its BIC is not worse.
* **High dimensions.** Bar features are P phases × d dims (e.g. 16 × 75 = 1200). With
  ``n_components`` the data are first projected on their leading principal components (an int, or a
  float in (0, 1) for the fraction of variance kept), the clustering and BIC run there, and
  ``centers_``/``variances_`` are then computed in the original space from the labels.
"""

from __future__ import annotations

import numpy as np

from ..errors import NotFittedError, ParameterError

__all__ = ["XMeans", "kmeans", "bic_spherical"]


def _sq_dist(X, C):
    """Squared Euclidean distances (N, K)."""
    d = (X * X).sum(1)[:, None] - 2.0 * X @ C.T + (C * C).sum(1)[None, :]
    return np.maximum(d, 0.0)


def _kmeanspp(X, k, rng):
    N = X.shape[0]
    centers = [X[rng.integers(N)]]
    d2 = _sq_dist(X, centers[0][None])[:, 0]
    for _ in range(1, k):
        total = d2.sum()
        if total <= 0:
            centers.append(X[rng.integers(N)])
        else:
            centers.append(X[rng.choice(N, p=d2 / total)])
        d2 = np.minimum(d2, _sq_dist(X, centers[-1][None])[:, 0])
    return np.array(centers)


def _lloyd(X, centers, max_iter=100):
    centers = centers.copy()
    labels = None
    for _ in range(max_iter):
        new = _sq_dist(X, centers).argmin(1)
        if labels is not None and np.array_equal(new, labels):
            break
        labels = new
        for j in range(centers.shape[0]):
            m = labels == j
            if m.any():
                centers[j] = X[m].mean(0)
    sse = ((X - centers[labels]) ** 2).sum()
    return labels, centers, float(sse)


def kmeans(X, k, n_init=4, rng=None, init=None, max_iter=100):
    """Plain k-means (Lloyd) with k-means++ seeding; the run with the lowest SSE.

    Parameters
    ----------
    X : ndarray, shape (N, D)
    k : int
    n_init : int
    rng : numpy.random.Generator
    init : ndarray, shape (k, D), optional
        Start from these centres instead (one run).

    Returns
    -------
    labels (N,), centers (k, D), sse float
    """
    rng = np.random.default_rng(rng)
    if init is not None:
        return _lloyd(X, np.asarray(init, float), max_iter)
    best = None
    for _ in range(max(1, n_init)):
        res = _lloyd(X, _kmeanspp(X, k, rng), max_iter)
        if best is None or res[2] < best[2]:
            best = res
    return best


def bic_spherical(counts, sse, N, D, shared=False, var_floor=1e-300):
    """Eq. 4 BIC of a partition into spherical Gaussian clusters (lower is better).

    Parameters
    ----------
    counts : ndarray, shape (K,)
        Points per cluster.
    sse : ndarray, shape (K,)
        Within-cluster sum of squares of each cluster.
    N, D : int
    shared : bool
        One variance for all clusters (Pelleg & Moore) instead of one per cluster.
    var_floor : float
        Lower bound on a variance (identical points).

    Returns
    -------
    float
    """
    counts = np.asarray(counts, float)
    sse = np.asarray(sse, float)
    keep = counts > 0
    counts, sse = counts[keep], sse[keep]
    K = counts.size
    weights = (counts * np.log(counts / N)).sum()
    if shared:
        var = max(sse.sum() / (N * D), var_floor)
        gauss = -0.5 * N * D * (np.log(2 * np.pi * var) + 1.0)
        d = D + 1          # mean + weight per cluster; K - 1 weights + 1 shared variance = K
    else:
        var = np.maximum(sse / (counts * D), var_floor)
        gauss = (-0.5 * counts * D * (np.log(2 * np.pi * var) + 1.0)).sum()
        d = D + 2          # mean + variance + weight per cluster, less one weight: K(D + 2) - 1
    n_params = K * d - (0 if shared else 1)
    return float(-2.0 * (weights + gauss) + n_params * np.log(N))


class XMeans:
    """BIC-driven divisive k-means (see the module docstring for the exact model).

    Parameters
    ----------
    max_clusters : int
    min_cluster_size : int
        A split whose smaller half has fewer points is refused.
    n_init : int
        k-means++ starts of each 2-means split.
    seed : int
    n_components : int or float, optional
        PCA before clustering (None: cluster X as it is).
    strict : bool
        Stop at the first split that does not improve the BIC (the paper's rule); default tries the
        other clusters first.
    refine : bool
        Final k-means over all points from the found centres.
    covariance : {"spherical", "shared"}
        One spherical variance per cluster (default) or one for all clusters.

    Attributes
    ----------
    labels_ : ndarray of int, shape (N,)
    centers_ : ndarray, shape (K, D)    mean of each cluster's points in the original space
    n_clusters_ : int
    variances_ : ndarray, shape (K,)     per-dimension variance within each cluster (original space)
    counts_ : ndarray of int, shape (K,)
    bic_ : float                         final BIC (in the clustered space)
    bic_history_ : list of float         BIC after 1, 2, ... clusters (each accepted split), then the
                                         refined value if refinement lowered it
    """

    def __init__(self, max_clusters=64, min_cluster_size=2, n_init=4, seed=0, n_components=None,
                 strict=False, refine=True, covariance="spherical"):
        self.max_clusters = max_clusters
        self.min_cluster_size = min_cluster_size
        self.n_init = n_init
        self.seed = seed
        self.n_components = n_components
        self.strict = strict
        self.refine = refine
        self.covariance = covariance

    def _project(self, X):
        nc = self.n_components
        if nc is None:
            return X
        mean = X.mean(0)
        U, s, Vt = np.linalg.svd(X - mean, full_matrices=False)
        if isinstance(nc, float) and 0 < nc < 1:
            frac = np.cumsum(s ** 2) / max((s ** 2).sum(), 1e-300)
            k = int(np.searchsorted(frac, nc) + 1)
        elif int(nc) >= 1:
            k = int(nc)
        else:
            raise ParameterError(f"n_components must be a positive int or a fraction in (0, 1), got {nc!r}")
        k = min(k, Vt.shape[0])
        self.components_ = Vt[:k]
        self.pca_mean_ = mean
        return U[:, :k] * s[:k]

    def fit(self, X):
        """Cluster the rows of X.

        Parameters
        ----------
        X : ndarray, shape (N, D)

        Returns
        -------
        self
        """
        X = np.asarray(X, float)
        if X.ndim != 2 or X.shape[0] < 1 or X.shape[1] < 1:
            raise ParameterError(f"X must be a non-empty (N, D) array, got shape {X.shape}")
        if not np.all(np.isfinite(X)):
            raise ParameterError("X must be finite")
        if self.max_clusters < 1 or self.min_cluster_size < 1:
            raise ParameterError("max_clusters and min_cluster_size must be at least 1")
        if self.covariance not in ("spherical", "shared"):
            raise ParameterError(f"covariance must be 'spherical' or 'shared', got {self.covariance!r}")
        rng = np.random.default_rng(self.seed)
        Z = self._project(X)
        N, D = Z.shape
        # identical points would give a zero variance and an infinite likelihood
        floor = max(float(Z.var(0).sum()) / D, 1e-300) * 1e-10
        shared = self.covariance == "shared"

        def bic_of(c, s):
            return bic_spherical(c, s, N, D, shared, floor)

        labels = np.zeros(N, int)
        centers = Z.mean(0, keepdims=True)
        sse_k = [float(((Z - centers[0]) ** 2).sum())]
        counts = [N]
        final = [False]
        bic = bic_of(counts, sse_k)
        history = [bic]
        while len(counts) < self.max_clusters:
            order = [j for j in np.argsort(sse_k)[::-1] if not final[j]]
            accepted = False
            for j in order:
                m = np.flatnonzero(labels == j)
                if m.size < 2 * self.min_cluster_size or sse_k[j] <= 0:
                    final[j] = True
                    continue
                sub_lab, sub_c, _ = kmeans(Z[m], 2, self.n_init, rng)
                n1 = int((sub_lab == 1).sum())
                if min(n1, m.size - n1) < self.min_cluster_size:
                    final[j] = True
                    if self.strict:
                        break
                    continue
                s0 = float(((Z[m[sub_lab == 0]] - sub_c[0]) ** 2).sum())
                s1 = float(((Z[m[sub_lab == 1]] - sub_c[1]) ** 2).sum())
                new_counts = counts[:j] + [m.size - n1, n1] + counts[j + 1:]
                new_sse = sse_k[:j] + [s0, s1] + sse_k[j + 1:]
                new_bic = bic_of(new_counts, new_sse)
                if new_bic < bic:
                    K = len(counts)
                    labels[m[sub_lab == 1]] = K
                    centers[j] = sub_c[0]
                    centers = np.vstack([centers, sub_c[1]])
                    counts[j], sse_k[j], final[j] = m.size - n1, s0, False
                    counts.append(n1)
                    sse_k.append(s1)
                    final.append(False)
                    bic = new_bic
                    history.append(bic)
                    accepted = True
                    break
                final[j] = True
                if self.strict:
                    break
            if not accepted:
                break
        if self.refine and len(counts) > 1:
            lab2, c2, sse2 = kmeans(Z, len(counts), init=centers)
            cnt2 = np.bincount(lab2, minlength=len(counts))
            if cnt2.min() >= self.min_cluster_size:
                sse_2 = [float(((Z[lab2 == k] - c2[k]) ** 2).sum()) for k in range(len(cnt2))]
                bic2 = bic_of(cnt2, sse_2)
                if bic2 <= bic:
                    if bic2 < bic:
                        history.append(bic2)
                    labels, bic = lab2, bic2
        # relabel 0..K-1 by decreasing size (stable, deterministic)
        cnt = np.bincount(labels)
        keep = np.flatnonzero(cnt > 0)
        order = keep[np.argsort(-cnt[keep], kind="stable")]
        remap = np.empty(cnt.size, int)
        remap[order] = np.arange(order.size)
        labels = remap[labels]
        K = order.size
        self.labels_ = labels
        self.n_clusters_ = K
        self.counts_ = np.bincount(labels, minlength=K)
        self.centers_ = np.stack([X[labels == k].mean(0) for k in range(K)])
        self.variances_ = np.array([((X[labels == k] - self.centers_[k]) ** 2).mean() for k in range(K)])
        self.bic_ = bic
        self.bic_history_ = history
        return self

    def predict(self, X):
        """Nearest centre (original space) for each row of X (N, D) -> (N,) int."""
        if not hasattr(self, "centers_"):
            raise NotFittedError("XMeans is not fitted yet: call fit(X) first")
        X = np.asarray(X, float)
        if X.ndim != 2 or X.shape[1] != self.centers_.shape[1]:
            raise ParameterError(f"X must be (N, {self.centers_.shape[1]}), got {X.shape}")
        return _sq_dist(X, self.centers_).argmin(1)
