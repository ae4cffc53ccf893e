"""Batched per-bar Gaussian processes from the circular beat trajectory to poses.

The model (Fukayama & Goto 2014, read as in DESIGN.md): inside one bar the beat trajectory is
``b = (sin 2πφ, cos 2πφ)`` for the bar phase ``φ`` in cycles, and the poses ``Y (n, d)`` are a GP in ``b``
with the squared-exponential kernel

    k(φ, φ') = s² exp(−λ²/2 |b − b'|²) = s² exp(−λ² (1 − cos 2π(φ − φ')))

plus noise variance ``σ²`` on the diagonal. All ``d`` output dimensions share the kernel, so

    log p(Y) = −(d/2) log|K| − ½ tr(Yᵀ K⁻¹ Y) − (n d / 2) log 2π.

Outputs are standardised per bar before fitting: the per-dimension mean of the bar is removed and the
whole bar is divided by ONE pooled scale (the RMS of the centred values over all frames and dimensions).
One pooled scale, not one per dimension, because the noise variance σ² is shared by all dimensions:
scaling each dimension to unit variance would blow a nearly still joint's jitter up to the size of a
swinging arm. With standardised outputs the paper's two parameters (σ, λ) are fitted and s² = 1; pass
``signal_variance=True`` to fit s² too.

Hyperparameters are fitted per bar by maximum likelihood over ``θ = (log σ², log λ[, log s²])`` with the
analytic gradient and Hessian, by a damped Newton method vectorised over all bars (every bar has its own
step and damping; bars are independent, so the summed objective separates). Two likelihood paths:

``exact``
    Any phases. Bars are grouped by their number of frames and each group is one batched Cholesky /
    inverse in NumPy. ``YYᵀ`` is formed once per bar, so an iteration costs O(n³) per bar whatever ``d``.
``fft``
    Phases equally spaced over the cycle, ``φ_j = φ_0 + j/n``: then ``K`` is circulant and diagonalised by the
    DFT; its eigenvalues are the DFT of its first row, ``log|K| = Σ log e_k`` and
    ``tr(Yᵀ K⁻¹ Y) = Σ_k P_k / e_k / n`` with ``P_k = Σ_dims |Ŷ_k|²`` — the same likelihood in O(n log n).
    A bar whose frames are not equally spaced over one cycle (a bar that is not a whole number of frames
    long, the normal case at 30 fps) is first RESAMPLED to ``n = number of its frames`` equal phase steps
    starting at its first frame's phase, by a periodic cubic spline (the model treats the bar as a
    cycle anyway). The fitted optimum then moves a little; ``benchmarks/gp.py`` measures by how much
    (real 56.25-frame bars: the 16-phase curves the two paths generate differ by a median 0.7 % of the
    bar's range, 90th percentile 3 %).
``auto`` (default)
    ``fft`` (with that resampling where needed).

Prediction is the posterior mean ``D* = K*ᵀ K⁻¹ Y`` (then times the scale, plus the mean). Note that it
is invariant to the scale, so :func:`predict_from_grid` needs only the centring.
"""

from __future__ import annotations

import numpy as np

from ..errors import NotFittedError, ParameterError

__all__ = [
    "BarGP",
    "kernel",
    "log_marginal_likelihood",
    "predict_from_grid",
    "resample_equal_steps",
    "standardize",
    "LOG_BOUNDS",
]

_LOG2PI = np.log(2.0 * np.pi)

#: Bounds on the log-parameters (natural log): σ² in [1e-6, 10] (outputs have unit RMS, so σ² above a
#: few means "all noise"), λ in [0.05, 100] (λ = 0.05 is a nearly constant bar; at 60 frames/bar, λ = 100
#: makes neighbouring frames nearly independent), s² in [1e-3, 1e3].
LOG_BOUNDS = {
    "noise_var": (np.log(1e-6), np.log(10.0)),
    "lam": (np.log(0.05), np.log(100.0)),
    "signal_var": (np.log(1e-3), np.log(1e3)),
}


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
# Vectorised damped Newton (maximisation), each row of θ its own problem
# ----------------------------------------------------------------------------------------------

def _newton(fun, theta0, lo, hi, max_iter=100, gtol=1e-6, xtol=1e-8):
    """Maximise independent objectives with Levenberg-damped Newton steps, projected on bounds.

    ``fun(theta, idx, want)`` evaluates the rows ``idx``; returns (f, g, H).
    Returns θ (B, p), f (B,), g (B, p), n_iter (B,), converged (B,).
    """
    theta = np.clip(np.array(theta0, float), lo, hi)
    B, p = theta.shape
    all_idx = np.arange(B)
    f, g, H = fun(theta, all_idx, "fgh")
    mu = np.full(B, 1e-3)
    n_iter = np.zeros(B, int)
    converged = np.zeros(B, bool)
    eye = np.eye(p)
    for _ in range(max_iter):
        # projected gradient: a component pushing against its bound does not count
        pg = g.copy()
        pg[(theta <= lo + 1e-12) & (g < 0)] = 0.0
        pg[(theta >= hi - 1e-12) & (g > 0)] = 0.0
        converged |= np.abs(pg).max(axis=1) < gtol * np.maximum(1.0, np.abs(f) * 1e-3)
        act = np.flatnonzero(~converged)
        if act.size == 0:
            break
        n_iter[act] += 1
        negH = -H[act]
        # make the damped matrix positive definite whatever the curvature
        lmin = np.linalg.eigvalsh(negH)[:, 0]
        scale = np.maximum(np.abs(np.diagonal(negH, axis1=1, axis2=2)).max(axis=1), 1e-12)
        shift = np.maximum(0.0, -lmin) * 1.01 + mu[act] * scale
        step = np.linalg.solve(negH + shift[:, None, None] * eye, g[act][:, :, None])[:, :, 0]
        # keep a step from running far in one go (log-params: 2 = a factor e² in one iteration)
        big = np.abs(step).max(axis=1)
        step *= np.minimum(1.0, 2.0 / np.maximum(big, 1e-300))[:, None]
        trial = np.clip(theta[act] + step, lo, hi)
        ft, _, _ = fun(trial, act, "f")
        ok = ft >= f[act] - 1e-12 * np.abs(f[act])
        acc = act[ok]
        rej = act[~ok]
        moved = np.abs(trial[ok] - theta[acc]).max(axis=1) if acc.size else np.zeros(0)
        if acc.size:
            theta[acc] = trial[ok]
            f2, g2, H2 = fun(theta, acc, "fgh")
            f[acc], g[acc], H[acc] = f2, g2, H2
            mu[acc] = np.maximum(mu[acc] * 0.2, 1e-9)
            converged[acc[moved < xtol]] = True
        if rej.size:
            mu[rej] *= 8.0
            converged[rej[mu[rej] > 1e12]] = True
    return theta, f, g, n_iter, converged


# ----------------------------------------------------------------------------------------------
# Helpers on bars
# ----------------------------------------------------------------------------------------------

def standardize(Y):
    """Per-bar centring and pooled scaling.

    Parameters
    ----------
    Y : ndarray, shape (n, d)

    Returns
    -------
    Z : ndarray, shape (n, d)
        ``(Y − mean) / scale``.
    mean : ndarray, shape (d,)
    scale : float
        RMS of ``Y − mean`` over all entries (1.0 for a bar where nothing moves).
    """
    Y = np.asarray(Y, float)
    mean = Y.mean(axis=0)
    Z = Y - mean
    scale = float(np.sqrt(np.mean(Z * Z))) if Z.size else 1.0
    if not scale > 1e-12:
        scale = 1.0
    return Z / scale, mean, scale


def is_equally_spaced(phases, tol=1e-7):
    """True when ``phases[j] = phases[0] + j/n`` (n = len(phases)) within ``tol`` cycles."""
    phases = np.asarray(phases, float)
    n = phases.size
    if n < 2:
        return False
    expected = phases[0] + np.arange(n) / n
    return bool(np.abs(phases - expected).max() < tol)


def resample_equal_steps(phases, Y, n=None):
    """Resample a bar to ``n`` equal phase steps starting at its first frame's phase.

    Periodic cubic spline through the frames, closed by the first frame one cycle later (the model
    treats the bar as a cycle anyway). Cubic, not linear: linear interpolation averages neighbouring
    frames, which removes noise and biases the fitted noise variance down (measured on real 56.25-frame
    bars: median shift of log σ² 0.35 with linear, 0.15 with cubic; see ``benchmarks/gp.py``).

    Parameters
    ----------
    phases : ndarray, shape (n_i,)
        Increasing phases in [0, 1).
    Y : ndarray, shape (n_i, d)
    n : int, optional
        Number of output points (default ``n_i``).

    Returns
    -------
    grid : ndarray, shape (n,)
        ``phases[0] + j/n`` (not wrapped into [0, 1); the kernel only sees differences).
    Yr : ndarray, shape (n, d)
    """
    from scipy.interpolate import CubicSpline

    phases = np.asarray(phases, float)
    Y = np.asarray(Y, float)
    n = phases.size if n is None else int(n)
    grid = phases[0] + np.arange(n) / n
    if is_equally_spaced(phases) and n == phases.size:
        return grid, Y.copy()
    spline = CubicSpline(np.concatenate([phases, [phases[0] + 1.0]]), np.concatenate([Y, Y[:1]], axis=0),
                         bc_type="periodic", axis=0)
    return grid, spline(grid)


def _check_bar(phases, Y, i=None):
    where = "" if i is None else f"bar {i}: "
    phases = np.asarray(phases, float)
    Y = np.asarray(Y, float)
    if Y.ndim == 1:
        Y = Y[:, None]
    if phases.ndim != 1 or Y.ndim != 2 or Y.shape[0] != phases.size:
        raise ParameterError(f"{where}phases must be (n,) and Y (n, d); got {phases.shape} and {Y.shape}")
    if phases.size < 3:
        raise ParameterError(f"{where}a bar needs at least 3 frames, got {phases.size}")
    if not (np.all(np.isfinite(phases)) and np.all(np.isfinite(Y))):
        raise ParameterError(f"{where}phases and poses must be finite")
    if phases.min() < 0.0 or phases.max() >= 1.0:
        raise ParameterError(f"{where}phases must lie in [0, 1), got [{phases.min()}, {phases.max()}]")
    if np.any(np.diff(phases) <= 0):
        raise ParameterError(f"{where}phases must be strictly increasing")
    return phases, Y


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


# ----------------------------------------------------------------------------------------------
# The estimator
# ----------------------------------------------------------------------------------------------

class BarGP:
    """One Gaussian process per bar, fitted for thousands of bars at once.

    Parameters
    ----------
    signal_variance : bool
        Fit a signal variance s² as well (default: s² = 1, the paper's two parameters (σ, λ)).
    method : {"auto", "exact", "fft"}
        Likelihood path (see the module docstring). ``"fft"``/``"auto"`` resample bars that are not
        equally spaced over the cycle to ``n_i`` equal steps; ``"exact"`` never resamples.
    max_iter : int
        Newton iterations per bar.
    n_starts : int
        Starts per bar: the likelihood is scanned on a coarse log grid of (σ², λ[, s²]) (11 × 11 [× 3])
        under the circulant path and Newton runs from the best ``n_starts`` grid points that are not
        neighbours of each other; the best optimum is kept. The exact path then refines that optimum.

    Attributes
    ----------
    noise_var_ : ndarray, shape (n_bars,)   σ²
    lam_ : ndarray, shape (n_bars,)         λ
    signal_var_ : ndarray, shape (n_bars,)  s² (ones unless ``signal_variance``)
    mean_ : ndarray, shape (n_bars, d)      per-bar mean removed before fitting
    scale_ : ndarray, shape (n_bars,)       per-bar pooled scale
    log_likelihood_ : ndarray, shape (n_bars,)
        Maximised log marginal likelihood of the standardised (and, on the fft path, resampled) bar.
    n_iter_ : ndarray, shape (n_bars,)
    converged_ : ndarray of bool, shape (n_bars,)
    resampled_ : ndarray of bool, shape (n_bars,)
    """

    def __init__(self, signal_variance=False, method="auto", max_iter=100, n_starts=3):
        self.signal_variance = signal_variance
        self.method = method
        self.max_iter = max_iter
        self.n_starts = n_starts

    # -- fitting ------------------------------------------------------------------------------
    def fit(self, phases_list, Y_list):
        """Fit every bar.

        Parameters
        ----------
        phases_list : sequence of ndarray, each shape (n_i,)
            Bar phases of the frames, increasing, in [0, 1).
        Y_list : sequence of ndarray, each shape (n_i, d)
            Poses of the frames (same ``d`` for all bars).

        Returns
        -------
        self
        """
        if self.method not in ("auto", "exact", "fft"):
            raise ParameterError(f"method must be 'auto', 'exact' or 'fft', got {self.method!r}")
        phases_list = list(phases_list)
        Y_list = list(Y_list)
        if len(phases_list) != len(Y_list) or not phases_list:
            raise ParameterError(f"need the same positive number of phase arrays and pose arrays, "
                                 f"got {len(phases_list)} and {len(Y_list)}")
        bars = [_check_bar(ph, Y, i) for i, (ph, Y) in enumerate(zip(phases_list, Y_list))]
        d = bars[0][1].shape[1]
        if any(Y.shape[1] != d for _, Y in bars):
            raise ParameterError("all bars must have the same number of output dimensions")
        p = 3 if self.signal_variance else 2
        n_bars = len(bars)
        mean = np.empty((n_bars, d))
        scale = np.empty(n_bars)
        train_ph, train_Z = [], []
        resampled = np.zeros(n_bars, bool)
        use_fft = self.method in ("auto", "fft")
        for i, (ph, Y) in enumerate(bars):
            Z, mean[i], scale[i] = standardize(Y)
            if use_fft and not is_equally_spaced(ph):
                ph, Z = resample_equal_steps(ph, Z)
                resampled[i] = True
            train_ph.append(ph)
            train_Z.append(Z)
        lo, hi = self._bounds(p)
        theta = np.empty((n_bars, p))
        ll = np.empty(n_bars)
        n_iter = np.zeros(n_bars, int)
        conv = np.zeros(n_bars, bool)
        lengths = np.array([len(ph) for ph in train_ph])
        for n in np.unique(lengths):
            idx = np.flatnonzero(lengths == n)
            Zg = np.stack([train_Z[i] for i in idx])
            phg = np.stack([train_ph[i] for i in idx])
            P = _power(Zg)
            fft_fun = self._fft_fun(P, n, d)
            th, f, it, cv = self._multistart(fft_fun, len(idx), p, lo, hi)
            if not use_fft:
                # the circulant optimum (exact for equal steps, close otherwise) starts the exact path
                S = Zg @ np.swapaxes(Zg, 1, 2)
                th, f, _, it2, cv = _newton(self._exact_fun(phg, S, d), th, lo, hi, max_iter=self.max_iter)
                it = it + it2
            theta[idx], ll[idx], n_iter[idx], conv[idx] = th, f, it, cv
        self.noise_var_ = np.exp(theta[:, 0])
        self.lam_ = np.exp(theta[:, 1])
        self.signal_var_ = np.exp(theta[:, 2]) if p == 3 else np.ones(n_bars)
        self.mean_, self.scale_ = mean, scale
        self.log_likelihood_ = ll
        self.n_iter_, self.converged_, self.resampled_ = n_iter, conv, resampled
        self.n_outputs_ = d
        self._train_phases = train_ph
        self._alpha = self._alphas(train_ph, train_Z)
        return self

    def _bounds(self, p):
        keys = ["noise_var", "lam", "signal_var"][:p]
        lo = np.array([LOG_BOUNDS[k][0] for k in keys])
        hi = np.array([LOG_BOUNDS[k][1] for k in keys])
        return lo, hi

    @staticmethod
    def _fft_fun(P, n, d):
        def fun(theta, idx, want):
            return _fft_terms(P[idx], n, d, theta, want)
        wrapped = _rows(fun)
        wrapped.power, wrapped.n, wrapped.d = P, n, d   # for the vectorised grid scan
        return wrapped

    @staticmethod
    def _exact_fun(phases, S, d):
        def fun(theta, idx, want):
            return _exact_terms(phases[idx], S[idx], d, theta, want)
        return _rows(fun)

    def _multistart(self, fft_fun, B, p, lo, hi):
        """Newton from the ``n_starts`` best points of a coarse grid, per bar; the best optimum wins.

        GP likelihoods have local optima (e.g. "all noise" against "all signal"); a grid under the cheap
        circulant likelihood finds the basins, Newton the optima.
        """
        sig = np.log(np.logspace(-5, 0, 11))
        lam = np.log(np.logspace(np.log10(0.2), np.log10(30.0), 11))
        amp = np.log(np.array([0.25, 1.0, 4.0])) if p == 3 else np.zeros(1)
        grid = np.array([(a, b, c) for a in sig for b in lam for c in amp])[:, :p]
        grid = np.clip(grid, lo, hi)
        F = _grid_loglik(fft_fun.power, fft_fun.n, fft_fun.d, grid)       # (B, G)
        order = np.argsort(-F, axis=1)
        ranked = grid[order]                                  # (B, G, p) best first
        far = np.ones(order.shape, bool)
        best = None
        for _ in range(max(1, self.n_starts)):
            if not far.any():
                break
            # per bar, the best grid point not next to one already started from (another basin)
            pick = np.argmax(far, axis=1)
            start = ranked[np.arange(B), pick]
            far &= np.abs(ranked - start[:, None, :]).max(axis=2) >= 0.7
            th, f, _, it, cv = _newton(fft_fun, start, lo, hi, max_iter=self.max_iter)
            if best is None:
                best = [th, f, it, cv]
            else:
                better = f > best[1]
                for arr, new in zip(best, (th, f, it, cv)):
                    arr[better] = new[better]
        return best

    def _alphas(self, train_ph, train_Z):
        alpha = [None] * len(train_ph)
        lengths = np.array([len(ph) for ph in train_ph])
        for n in np.unique(lengths):
            idx = np.flatnonzero(lengths == n)
            Zg = np.stack([train_Z[i] for i in idx])
            args = (self.lam_[idx], self.noise_var_[idx], self.signal_var_[idx])
            if all(is_equally_spaced(train_ph[i]) for i in idx):
                a = _alpha_fft(n, Zg, *args)
            else:
                a = _alpha_exact(np.stack([train_ph[i] for i in idx]), Zg, *args)
            for k, i in enumerate(idx):
                alpha[i] = a[k]
        return alpha

    # -- prediction ---------------------------------------------------------------------------
    def _check_fitted(self):
        if not hasattr(self, "lam_"):
            raise NotFittedError("BarGP is not fitted yet: call fit(phases_list, Y_list) first")

    def predict_one(self, i, phases):
        """Posterior mean of bar ``i`` at ``phases`` (m,) -> (m, d), in the original units."""
        self._check_fitted()
        i = int(i)
        if not 0 <= i < len(self.lam_):
            raise ParameterError(f"bar index {i} out of range 0..{len(self.lam_) - 1}")
        phases = np.atleast_1d(np.asarray(phases, float))
        Ks = kernel(phases, self._train_phases[i], self.lam_[i], self.signal_var_[i])
        return (Ks @ self._alpha[i]) * self.scale_[i] + self.mean_[i]

    def predict(self, phases_new, bars=None):
        """Posterior means of many bars at the same new phases.

        Parameters
        ----------
        phases_new : ndarray, shape (m,)
        bars : sequence of int, optional
            Which bars (default all).

        Returns
        -------
        ndarray, shape (n_bars, m, d)
        """
        self._check_fitted()
        bars = np.arange(len(self.lam_)) if bars is None else np.asarray(bars, int)
        phases_new = np.atleast_1d(np.asarray(phases_new, float))
        out = np.empty((len(bars), phases_new.size, self.n_outputs_))
        lengths = np.array([len(self._train_phases[i]) for i in bars])
        for n in np.unique(lengths):
            sel = np.flatnonzero(lengths == n)
            ids = bars[sel]
            ph = np.stack([self._train_phases[i] for i in ids])
            Ks = kernel(phases_new[None, :], ph, self.lam_[ids], self.signal_var_[ids])
            A = np.stack([self._alpha[i] for i in ids])
            out[sel] = (Ks @ A) * self.scale_[ids][:, None, None] + self.mean_[ids][:, None, :]
        return out


def _rows(fun):
    """Adapt ``fun(theta_rows, idx, want)`` so callers may pass θ for all bars or only for ``idx``."""
    def wrapped(theta, idx, want):
        if theta.shape[0] != len(idx):
            theta = theta[idx]
        return fun(theta, idx, want)
    return wrapped
