"""Batched per-bar Gaussian processes from the circular beat trajectory to poses: :class:`BarGP` fits one
GP per bar (the model, its likelihood and posterior mean are :mod:`.gp_model`) for thousands of bars at once.

Outputs are standardised per bar before fitting: the per-dimension mean of the bar is removed and the
whole bar is divided by ONE pooled scale (the RMS of the centred values over all frames and dimensions).
One pooled scale, not one per dimension, because the noise variance σ² is shared by all dimensions:
scaling each dimension to unit variance would blow a nearly still joint's jitter up to the size of a
swinging arm. With standardised outputs the paper's two parameters (σ, λ) are fitted and s² = 1; pass
``signal_variance=True`` to fit s² too.

Hyperparameters are fitted per bar by maximum likelihood over ``θ = (log σ², log λ[, log s²])`` with the
analytic gradient and Hessian, by a damped Newton method vectorised over all bars (every bar has its own
step and damping; bars are independent, so the summed objective separates). The likelihood path
(:mod:`.gp_model`) is ``exact`` (any phases) or ``fft`` (equally spaced phases):

``fft`` and ``auto`` (default)
    A bar whose frames are not equally spaced over one cycle (a bar that is not a whole number of frames
    long, the normal case at 30 fps) is first RESAMPLED to ``n = number of its frames`` equal phase steps
    starting at its first frame's phase, by a periodic cubic spline (the model treats the bar as a
    cycle anyway). The fitted optimum then moves a little; ``benchmarks/train.py --part gp`` measures by how much
    (real 56.25-frame bars: the 16-phase curves the two paths generate differ by a median 0.7 % of the
    bar's range, 90th percentile 3 %).
``exact``
    Never resamples; the circulant optimum starts Newton on the exact likelihood.
"""

from __future__ import annotations

import numpy as np

from ..errors import NotFittedError, ParameterError
from .gp_model import (_alpha_exact, _alpha_fft, _exact_terms, _fft_terms, _grid_loglik, _power, is_equally_spaced,
                       kernel)

__all__ = [
    "BarGP",
    "resample_equal_steps",
    "standardize",
    "LOG_BOUNDS",
]

#: Bounds on the log-parameters (natural log): σ² in [1e-6, 10] (outputs have unit RMS, so σ² above a
#: few means "all noise"), λ in [0.05, 100] (λ = 0.05 is a nearly constant bar; at 60 frames/bar, λ = 100
#: makes neighbouring frames nearly independent), s² in [1e-3, 1e3].
LOG_BOUNDS = {
    "noise_var": (np.log(1e-6), np.log(10.0)),
    "lam": (np.log(0.05), np.log(100.0)),
    "signal_var": (np.log(1e-3), np.log(1e3)),
}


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


def resample_equal_steps(phases, Y, n=None):
    """Resample a bar to ``n`` equal phase steps starting at its first frame's phase.

    Periodic cubic spline through the frames, closed by the first frame one cycle later (the model
    treats the bar as a cycle anyway). Cubic, not linear: linear interpolation averages neighbouring
    frames, which removes noise and biases the fitted noise variance down (measured on real 56.25-frame
    bars: median shift of log σ² 0.35 with linear, 0.15 with cubic; see ``benchmarks/train.py --part gp``).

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
