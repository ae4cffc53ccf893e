"""The per-bar Gaussian process model: kernel, marginal likelihood (two paths) and posterior mean.

The model (Fukayama & Goto 2014, read as in DESIGN.md): inside one bar the beat trajectory is
``b = (sin 2πφ, cos 2πφ)`` for the bar phase ``φ`` in cycles, and the poses ``Y (n, d)`` are a GP in ``b``
with the squared-exponential kernel

    k(φ, φ') = s² exp(−λ²/2 |b − b'|²) = s² exp(−λ² (1 − cos 2π(φ − φ')))

plus noise variance ``σ²`` on the diagonal. All ``d`` output dimensions share the kernel, so

    log p(Y) = −(d/2) log|K| − ½ tr(Yᵀ K⁻¹ Y) − (n d / 2) log 2π.

The likelihood, its analytic gradient and Hessian in ``θ = (log σ², log λ[, log s²])`` come batched over
bars, on two paths:

``exact``
    Any phases. Bars are grouped by their number of frames and each group is one batched Cholesky /
    inverse in NumPy. ``YYᵀ`` is formed once per bar, so an iteration costs O(n³) per bar whatever ``d``.
``fft``
    Phases equally spaced over the cycle, ``φ_j = φ_0 + j/n``: then ``K`` is circulant and diagonalised by the
    DFT; its eigenvalues are the DFT of its first row, ``log|K| = Σ log e_k`` and
    ``tr(Yᵀ K⁻¹ Y) = Σ_k P_k / e_k / n`` with ``P_k = Σ_dims |Ŷ_k|²`` — the same likelihood in O(n log n).

Prediction is the posterior mean ``D* = K*ᵀ K⁻¹ Y`` (then times the scale, plus the mean). Note that it
is invariant to the scale, so :func:`predict_from_grid` needs only the centring.

The fitting of thousands of bars at once (standardising, resampling, Newton) is :mod:`.gp`.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError

__all__ = [
    "is_equally_spaced",
    "kernel",
    "log_marginal_likelihood",
    "predict_from_grid",
]

_LOG2PI = np.log(2.0 * np.pi)


# ----------------------------------------------------------------------------------------------
# Kernel and its derivatives in the log-parameters
# ----------------------------------------------------------------------------------------------

def _u(dphi):
    """1 − cos 2πΔφ, i.e. |b − b'|² / 2."""
    return 1.0 - np.cos(2.0 * np.pi * dphi)


def kernel(phases_a, phases_b, lam, signal_var=1.0):
    """Noise-free kernel matrix between two sets of phases.

    Parameters
    ----------
    phases_a : ndarray, shape (..., n)
    phases_b : ndarray, shape (..., m)
    lam : float or ndarray, shape (...)
        The paper's λ (inverse length scale on the 2-D beat trajectory).
    signal_var : float or ndarray, shape (...)

    Returns
    -------
    ndarray, shape (..., n, m)
    """
    phases_a = np.asarray(phases_a, float)
    phases_b = np.asarray(phases_b, float)
    lam = np.asarray(lam, float)[..., None, None]
    s2 = np.asarray(signal_var, float)[..., None, None]
    u = _u(phases_a[..., :, None] - phases_b[..., None, :])
    return s2 * np.exp(-(lam ** 2) * u)


def _split(theta, p):
    """θ (B, p) -> σ², λ², s² (each (B,))."""
    sig2 = np.exp(theta[:, 0])
    lam2 = np.exp(2.0 * theta[:, 1])
    s2 = np.exp(theta[:, 2]) if p == 3 else np.ones(theta.shape[0])
    return sig2, lam2, s2


def _kernel_terms(u, theta, p):
    """Covariance and its first/second derivatives wrt θ, on a grid of u = 1 − cos 2πΔφ.

    ``u`` has shape (B, ...) and the returned arrays (B, ...) for K_f (noise-free part), and lists
    dK[i], d2K[i][j] of the noise-free part (the noise term is handled by the caller because it sits
    on the diagonal / the zero lag only).
    """
    sig2, lam2, s2 = _split(theta, p)
    shape = (-1,) + (1,) * (u.ndim - 1)
    lam2 = lam2.reshape(shape)
    s2 = s2.reshape(shape)
    kf = s2 * np.exp(-lam2 * u)
    # θ_1 = log λ: ∂/∂θ_1 exp(−λ² u) = −2λ²u · exp(..)
    t = -2.0 * lam2 * u
    dl = kf * t
    dll = kf * (t * t + 2.0 * t)
    dK = [None, dl] + ([kf] if p == 3 else [])
    d2K = [[None, None, None], [None, dll, dl], [None, dl, kf]]
    return kf, dK, d2K


# ----------------------------------------------------------------------------------------------
# Exact path: batched over bars of the same length
# ----------------------------------------------------------------------------------------------

def _exact_terms(phases, S, d, theta, want="fgh"):
    """Log marginal likelihood (+ gradient, Hessian) for a batch of same-length bars.

    Parameters
    ----------
    phases : (B, n)
    S : (B, n, n)  Y Yᵀ of the standardised outputs
    d : int        number of output dimensions
    theta : (B, p)

    Returns
    -------
    f (B,), g (B, p) or None, H (B, p, p) or None
    """
    B, n = phases.shape
    p = theta.shape[1]
    u = _u(phases[:, :, None] - phases[:, None, :])
    kf, dK, d2K = _kernel_terms(u, theta, p)
    sig2 = np.exp(theta[:, 0])
    eye = np.eye(n)
    K = kf + sig2[:, None, None] * eye
    L = np.linalg.cholesky(K)
    logdet = 2.0 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(axis=1)
    M = np.linalg.inv(K)
    M = 0.5 * (M + np.swapaxes(M, 1, 2))
    quad = np.einsum("bij,bji->b", M, S)
    f = -0.5 * d * logdet - 0.5 * quad - 0.5 * n * d * _LOG2PI
    if "g" not in want:
        return f, None, None
    dK = list(dK)
    dK[0] = sig2[:, None, None] * eye
    Q = M @ S @ M
    A = [M @ dK[i] for i in range(p)]
    g = np.empty((B, p))
    for i in range(p):
        g[:, i] = -0.5 * d * np.trace(A[i], axis1=1, axis2=2) + 0.5 * np.einsum("bij,bij->b", dK[i], Q)
    if "h" not in want:
        return f, g, None
    H = np.empty((B, p, p))
    AQ = [A[i] @ Q for i in range(p)]
    for i in range(p):
        for j in range(i, p):
            Kij = d2K[i][j]
            if i == 0 and j == 0:
                Kij = dK[0]
            if Kij is None:  # mixed noise / kernel derivative is zero
                t1 = 0.0
                t3 = 0.0
            else:
                t1 = -0.5 * d * np.einsum("bij,bji->b", M, Kij)
                t3 = 0.5 * np.einsum("bij,bij->b", Kij, Q)
            t2 = 0.5 * d * np.einsum("bij,bji->b", A[i], A[j])
            t4 = -np.einsum("bij,bij->b", dK[j], AQ[i])
            H[:, i, j] = H[:, j, i] = t1 + t2 + t3 + t4
    return f, g, H


# ----------------------------------------------------------------------------------------------
# FFT path: circulant K for equally spaced phases
# ----------------------------------------------------------------------------------------------

def _power(Y):
    """P_k = Σ_dims |DFT_k(Y)|², shape (B, n) for Y (B, n, d).

    Y is real, so its DFT is conjugate-symmetric (|F_k| = |F_{n-k}|): the real FFT's half
    spectrum is computed and mirrored, at half the cost of a complex FFT.
    """
    n = Y.shape[1]
    F = np.fft.rfft(Y, axis=1)
    half = (F.real ** 2 + F.imag ** 2).sum(axis=2)           # (B, n // 2 + 1)
    k = np.arange(n)
    return half[:, np.minimum(k, n - k)]


def _grid_loglik(P, n, d, grid):
    """Circulant log-likelihood of every bar at every grid point, shape (B, G).

    On equally spaced phases the kernel's eigenvalues depend on the hyperparameters only, not on
    the bar, so a grid of G points costs G small FFTs and one (B, n) x (n, G) product.

    Parameters
    ----------
    P : ndarray, shape (B, n)
        Power spectra of the standardised bars (:func:`_power`).
    grid : ndarray, shape (G, p)
        Log-parameters (log σ², log λ[, log s²]).
    """
    G, p = grid.shape
    lam = np.exp(grid[:, 1])
    s2 = np.exp(grid[:, 2]) if p == 3 else np.ones(G)
    c = kernel(np.zeros((G, 1)), np.broadcast_to(np.arange(n) / n, (G, n)), lam, s2)[:, 0, :]
    e = np.maximum(np.fft.fft(c, axis=1).real + np.exp(grid[:, 0])[:, None], 1e-300)      # (G, n)
    return (-0.5 * d * np.log(e).sum(axis=1)[None, :] - 0.5 * (P @ (1.0 / e).T) / n
            - 0.5 * n * d * _LOG2PI)


def _fft_terms(P, n, d, theta, want="fgh"):
    """Same as :func:`_exact_terms` for circulant K, from the power spectrum P (B, n)."""
    B = P.shape[0]
    p = theta.shape[1]
    lags = np.arange(n) / n
    u = np.broadcast_to(_u(lags), (B, n))
    kf, dK, d2K = _kernel_terms(u, theta, p)
    sig2 = np.exp(theta[:, 0])
    # first row of K is symmetric (c_j = c_{n-j}), so its DFT is real
    e = np.fft.fft(kf, axis=1).real + sig2[:, None]
    e = np.maximum(e, 1e-300)
    f = -0.5 * d * np.log(e).sum(axis=1) - 0.5 * (P / e).sum(axis=1) / n - 0.5 * n * d * _LOG2PI
    if "g" not in want:
        return f, None, None
    de = [np.broadcast_to(sig2[:, None], (B, n))] + [np.fft.fft(x, axis=1).real for x in dK[1:]]
    w1 = -0.5 * d / e + 0.5 * P / (n * e * e)        # ∂f/∂e_k
    g = np.stack([(w1 * de[i]).sum(axis=1) for i in range(p)], axis=1)
    if "h" not in want:
        return f, g, None
    w2 = 0.5 * d / (e * e) - P / (n * e ** 3)         # ∂²f/∂e_k²
    H = np.empty((B, p, p))
    for i in range(p):
        for j in range(i, p):
            if i == 0 and j == 0:
                d2e = de[0]
            elif d2K[i][j] is None:
                d2e = None
            else:
                d2e = np.fft.fft(d2K[i][j], axis=1).real
            h = (w2 * de[i] * de[j]).sum(axis=1)
            if d2e is not None:
                h = h + (w1 * d2e).sum(axis=1)
            H[:, i, j] = H[:, j, i] = h
    return f, g, H


# ----------------------------------------------------------------------------------------------
# One bar's likelihood, and the posterior mean
# ----------------------------------------------------------------------------------------------

def is_equally_spaced(phases, tol=1e-7):
    """True when ``phases[j] = phases[0] + j/n`` (n = len(phases)) within ``tol`` cycles."""
    phases = np.asarray(phases, float)
    n = phases.size
    if n < 2:
        return False
    expected = phases[0] + np.arange(n) / n
    return bool(np.abs(phases - expected).max() < tol)


def _theta_array(log_params):
    theta = np.atleast_2d(np.asarray(log_params, float))
    if theta.shape[1] not in (2, 3):
        raise ParameterError("log_params must be (log σ², log λ) or (log σ², log λ, log s²)")
    return theta


def log_marginal_likelihood(phases, Y, log_params, method="exact"):
    """Log marginal likelihood of one bar and its gradient in the log-parameters.

    Parameters
    ----------
    phases : ndarray, shape (n,)
    Y : ndarray, shape (n, d)
        Outputs exactly as given (no centring or scaling is done here).
    log_params : array_like, shape (2,) or (3,)
        ``(log σ², log λ)`` or ``(log σ², log λ, log s²)``.
    method : {"exact", "fft"}
        ``"fft"`` requires equally spaced phases (see :func:`is_equally_spaced`).

    Returns
    -------
    value : float
    grad : ndarray, shape (2,) or (3,)
    """
    phases = np.asarray(phases, float)
    Y = np.asarray(Y, float)
    if Y.ndim == 1:
        Y = Y[:, None]
    theta = _theta_array(log_params)
    n, d = Y.shape
    if method == "fft":
        if not is_equally_spaced(phases):
            raise ParameterError("method='fft' needs equally spaced phases phi_0 + j/n")
        f, g, _ = _fft_terms(_power(Y[None]), n, d, theta, "fg")
    elif method == "exact":
        f, g, _ = _exact_terms(phases[None], (Y @ Y.T)[None], d, theta, "fg")
    else:
        raise ParameterError(f"method must be 'exact' or 'fft', got {method!r}")
    return float(f[0]), g[0]


def _hessian(phases, Y, log_params, method="exact"):
    """Analytic Hessian of :func:`log_marginal_likelihood` (for tests)."""
    phases = np.asarray(phases, float)
    Y = np.asarray(Y, float)
    theta = _theta_array(log_params)
    n, d = Y.shape
    if method == "fft":
        return _fft_terms(_power(Y[None]), n, d, theta, "fgh")[2][0]
    return _exact_terms(phases[None], (Y @ Y.T)[None], d, theta, "fgh")[2][0]


def _alpha_exact(phases, Z, lam, sig2, s2):
    """K⁻¹ Z for a batch of same-length bars: phases (B, n), Z (B, n, d) -> (B, n, d)."""
    K = kernel(phases, phases, lam, s2) + sig2[:, None, None] * np.eye(phases.shape[1])
    return np.linalg.solve(K, Z)


def _alpha_fft(n, Z, lam, sig2, s2):
    """K⁻¹ Z for circulant K (equally spaced phases), Z (B, n, d)."""
    c = kernel(np.zeros((len(lam), 1)), (np.arange(n) / n)[None, :].repeat(len(lam), 0), lam, s2)[:, 0, :]
    # The eigenvalues are real and symmetric, so real FFTs of the data suffice (half the work).
    e = np.fft.rfft(c, axis=1).real + sig2[:, None]
    return np.fft.irfft(np.fft.rfft(Z, axis=1) / e[:, :, None], n=n, axis=1)


def predict_from_grid(curve, lam, noise_var, phases_new, signal_var=1.0):
    """GP posterior mean at new phases, given a curve observed on P equally spaced phases j/P.

    This is how a style renders a cluster: the cluster is stored as its mean curve on a canonical phase
    grid plus hyperparameters. The curve's per-dimension mean is removed before and added after (the GP
    is zero-mean); no scaling is needed because the posterior mean is linear in the outputs.

    Parameters
    ----------
    curve : ndarray, shape (P, d)
        Values at phases ``j / P``, j = 0..P-1.
    lam, noise_var, signal_var : float
        Hyperparameters as fitted on standardised bars.
    phases_new : ndarray, shape (m,)

    Returns
    -------
    ndarray, shape (m, d)
    """
    curve = np.asarray(curve, float)
    if curve.ndim == 1:
        curve = curve[:, None]
    P = curve.shape[0]
    lam_a = np.array([float(lam)])
    mean = curve.mean(axis=0)
    alpha = _alpha_fft(P, (curve - mean)[None], lam_a, np.array([float(noise_var)]),
                       np.array([float(signal_var)]))[0]
    Ks = kernel(np.asarray(phases_new, float), np.arange(P) / P, lam_a[0], float(signal_var))
    return Ks @ alpha + mean

