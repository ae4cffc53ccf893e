"""Tests of X-means: cluster counts on synthetic mixtures, and agreement with pyclustering's xmeans."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sklearn.metrics import adjusted_rand_score as ari

from gpchoreo.learn.cluster import XMeans, bic_spherical, kmeans
from gpchoreo.errors import NotFittedError, ParameterError


def mixture(rng, K, D, sep, n=60, unequal=False):
    sizes = rng.integers(20, 120, K) if unequal else np.full(K, n)
    sd = rng.uniform(0.6, 1.4, K) if unequal else np.ones(K)
    C = rng.normal(size=(K, D)) * sep
    X = np.concatenate([C[k] + sd[k] * rng.normal(size=(sizes[k], D)) for k in range(K)])
    return X, np.repeat(np.arange(K), sizes)


def pyclustering_xmeans(X, monkeypatch):
    pytest.importorskip("pyclustering")
    # pyclustering 0.10 still calls numpy.warnings, which numpy 2 removed
    monkeypatch.setattr(np, "warnings", warnings, raising=False)
    from pyclustering.cluster.center_initializer import kmeans_plusplus_initializer
    from pyclustering.cluster.xmeans import splitting_type, xmeans
    init = kmeans_plusplus_initializer(X, 1, random_state=0).initialize()
    xm = xmeans(X, init, kmax=64, criterion=splitting_type.BAYESIAN_INFORMATION_CRITERION,
                ccore=False, random_state=0)
    xm.process()
    labels = np.empty(len(X), int)
    for i, c in enumerate(xm.get_clusters()):
        labels[c] = i
    return labels


@pytest.mark.parametrize("K,D,sep", [(1, 5, 0.0), (3, 2, 8.0), (5, 10, 6.0), (8, 20, 5.0), (12, 50, 4.0),
                                     (6, 200, 3.0)])
def test_recovers_known_k_and_agrees_with_pyclustering(K, D, sep, monkeypatch):
    X, y = mixture(np.random.default_rng(K * 100 + D), K, D, sep)
    m = XMeans(seed=0).fit(X)
    assert m.n_clusters_ == K
    assert ari(y, m.labels_) > 0.99
    ref = pyclustering_xmeans(X, monkeypatch)
    assert len(np.unique(ref)) == m.n_clusters_
    assert ari(ref, m.labels_) > 0.99
    # BIC went down at every accepted step
    assert np.all(np.diff(m.bic_history_) < 0)
    assert len(m.bic_history_) >= m.n_clusters_


@pytest.mark.parametrize("K,D,sep", [(4, 3, 3.0), (7, 8, 2.5), (10, 16, 2.0)])
def test_harder_mixtures_close_to_pyclustering(K, D, sep, monkeypatch):
    X, y = mixture(np.random.default_rng(2 + K), K, D, sep, unequal=True)
    m = XMeans(seed=0).fit(X)
    ref = pyclustering_xmeans(X, monkeypatch)
    assert abs(m.n_clusters_ - K) <= 1
    assert abs(m.n_clusters_ - len(np.unique(ref))) <= 1
    assert ari(ref, m.labels_) > 0.8
    assert ari(y, m.labels_) > 0.8


def test_pca_on_high_dimensional_features():
    # like bar curves: a few latent moves embedded in 1200 dims (an orthonormal map keeps the clusters
    # spherical, the model's assumption), plus noise in every dimension
    rng = np.random.default_rng(5)
    X0, y = mixture(rng, 6, 8, 4.0, n=50)
    Q = np.linalg.qr(rng.normal(size=(1200, 8)))[0]
    X = X0 @ Q.T + 0.05 * rng.normal(size=(X0.shape[0], 1200))
    m = XMeans(seed=0, n_components=0.95).fit(X)
    assert m.components_.shape[1] == 1200 and m.components_.shape[0] <= 20
    assert m.n_clusters_ == 6 and ari(y, m.labels_) > 0.99
    assert m.centers_.shape == (6, 1200) and m.variances_.shape == (6,)
    np.testing.assert_array_equal(m.predict(X), m.labels_)


def test_deterministic_sizes_sorted_and_limits():
    X, _ = mixture(np.random.default_rng(9), 5, 4, 6.0)
    a = XMeans(seed=3).fit(X)
    b = XMeans(seed=3).fit(X)
    np.testing.assert_array_equal(a.labels_, b.labels_)
    assert np.all(np.diff(a.counts_) <= 0)
    assert XMeans(max_clusters=3).fit(X).n_clusters_ == 3
    big = XMeans(min_cluster_size=100).fit(X)   # no half may have fewer than 100 of the 300 points
    assert big.counts_.min() >= 100


def test_identical_points_and_tiny_inputs():
    X = np.zeros((10, 3))
    assert XMeans().fit(X).n_clusters_ == 1
    X = np.r_[np.zeros((5, 2)), np.ones((5, 2)) * 10]
    m = XMeans().fit(X)
    assert m.n_clusters_ == 2
    assert XMeans().fit(np.ones((1, 4))).n_clusters_ == 1


def test_bic_prefers_true_partition():
    X, y = mixture(np.random.default_rng(1), 3, 4, 6.0)
    N, D = X.shape

    def bic(labels, shared):
        counts = np.bincount(labels)
        sse = [((X[labels == k] - X[labels == k].mean(0)) ** 2).sum() for k in range(counts.size)]
        return bic_spherical(counts, sse, N, D, shared)

    for shared in (False, True):
        assert bic(y, shared) < bic(np.zeros(N, int), shared)
        lab4, _, _ = kmeans(X, 6, rng=0)
        assert bic(y, shared) < bic(lab4, shared)


def test_bad_input():
    with pytest.raises(ParameterError):
        XMeans().fit(np.zeros((0, 3)))
    with pytest.raises(ParameterError):
        XMeans().fit(np.array([[np.nan, 1.0]]))
    with pytest.raises(ParameterError):
        XMeans(covariance="full").fit(np.zeros((4, 2)))
    with pytest.raises(NotFittedError):
        XMeans().predict(np.zeros((2, 2)))
