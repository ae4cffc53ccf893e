"""Tests of the batched per-bar GP on real bars, against finite differences, scikit-learn and GPy."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from gpchoreo.learn import gp, gp_model
from gpchoreo.body import quat
from gpchoreo.errors import NotFittedError, ParameterError
from gpchoreo.body.motion import load_motion

from conftest import DATA

# The paper's 81 dims: positions of 3 bones and quaternions of 18 (raw VMD channels).
POS = ["センター", "左足ＩＫ", "右足ＩＫ"]
ROT = ["センター", "下半身", "上半身", "上半身2", "首", "頭", "左肩", "左腕", "左ひじ", "左手首",
       "右肩", "右腕", "右ひじ", "右手首", "左足", "右足", "左足ＩＫ", "右足ＩＫ"]


def channels(m):
    """Raw position / quaternion channels (n_frames, 81), quaternions on one continuous hemisphere."""
    out = []
    for b in POS:
        i = m.bone_index(b)
        out.append(np.zeros((m.n_frames, 3)) if i is None else m.positions[:, i])
    for b in ROT:
        i = m.bone_index(b)
        q = np.tile([0, 0, 0, 1.0], (m.n_frames, 1)) if i is None else quat.hemisphere_continuous(m.quaternions[:, i])
        out.append(q if q[0, 3] >= 0 else -q)
    return np.concatenate(out, axis=1)


@pytest.fixture(scope="module")
def loop_bars():
    """The 7 dance loops: each exactly one bar of 60 frames at phases j/60."""
    bars = []
    for path in sorted((DATA / "dances" / "dance_loops").glob("*.vmd")):
        Y = channels(load_motion(path))[:60]
        bars.append((np.arange(60) / 60.0, Y))
    return bars


@pytest.fixture(scope="module")
def odd_bars():
    """Bars cut from a real dance at 128 BPM (56.25 frames a bar): phases not on a j/n grid."""
    Y = channels(load_motion(DATA / "dances" / "rough" / "GFRIEND_Rough.vmd"))
    tau = 30 * 60 / 128 * 4
    bars = []
    for start in (600.4, 900.7, 1200.1):
        f = np.arange(int(np.ceil(start)), int(np.ceil(start + tau)))
        bars.append(((f - start) / tau, Y[f]))
    return bars


def _fd(fun, th, eps=1e-6):
    return np.array([(fun(th + eps * e) - fun(th - eps * e)) / (2 * eps) for e in np.eye(len(th))])


@pytest.mark.parametrize("p", [2, 3])
def test_gradient_and_hessian_vs_finite_differences(loop_bars, odd_bars, p):
    cases = [(loop_bars[1], "fft"), (loop_bars[1], "exact"), (odd_bars[0], "exact")]
    th = np.array([np.log(0.02), np.log(3.0), 0.2][:p])
    for (ph, Y), method in cases:
        Z = gp.standardize(Y)[0]
        f, g = gp_model.log_marginal_likelihood(ph, Z, th, method)
        gn = _fd(lambda t: gp_model.log_marginal_likelihood(ph, Z, t, method)[0], th)
        np.testing.assert_allclose(g, gn, rtol=1e-5, atol=1e-4)
        H = gp_model._hessian(ph, Z, th, method)
        Hn = np.stack([_fd(lambda t: gp_model.log_marginal_likelihood(ph, Z, t, method)[1][i], th) for i in range(p)])
        np.testing.assert_allclose(H, Hn, rtol=1e-5, atol=1e-3)


def test_fft_likelihood_equals_exact_on_equal_steps(loop_bars):
    for ph, Y in loop_bars[:3]:
        Z = gp.standardize(Y)[0]
        for th in ([np.log(1e-3), np.log(5.0)], [np.log(0.3), np.log(0.5), np.log(2.0)]):
            fe, ge = gp_model.log_marginal_likelihood(ph + 0.0123, Z, th, "exact")
            ff, gf = gp_model.log_marginal_likelihood(ph, Z, th, "fft")
            assert abs(fe - ff) < 1e-8 * abs(fe)
            np.testing.assert_allclose(ge, gf, rtol=1e-7, atol=1e-7)


def _sklearn_fit(ph, Z, signal=False, start=None):
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, WhiteKernel, ConstantKernel
    X = np.c_[np.sin(2 * np.pi * ph), np.cos(2 * np.pi * ph)]
    amp = ConstantKernel(1.0, (1e-3, 1e3) if signal else "fixed")
    # RBF on b = (sin, cos): exp(-|b-b'|^2 / (2 l^2)), so the paper's lambda = 1 / l
    lam0, noise0 = (2.0, 0.1) if start is None else start
    k = amp * RBF(1 / lam0, (1 / 100, 1 / 0.05)) + WhiteKernel(noise0, (1e-6, 10.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = GaussianProcessRegressor(k, alpha=0.0, n_restarts_optimizer=3 if start is None else 0,
                                     random_state=0).fit(X, Z)
    kk = r.kernel_
    return r, dict(lam=1.0 / kk.k1.k2.length_scale, noise=kk.k2.noise_level,
                   s2=kk.k1.k1.constant_value, ll=r.log_marginal_likelihood_value_)


@pytest.mark.parametrize("which,method", [("loop", "auto"), ("loop", "exact"), ("odd", "exact")])
def test_fit_matches_sklearn(loop_bars, odd_bars, which, method):
    bars = loop_bars[:4] if which == "loop" else odd_bars
    model = gp.BarGP(method=method).fit([b[0] for b in bars], [b[1] for b in bars])
    assert model.converged_.all()
    assert not model.resampled_.any()
    pn = np.linspace(0, 1, 23, endpoint=False)
    pred = model.predict(pn)
    for i, (ph, Y) in enumerate(bars):
        Z, mu, sc = gp.standardize(Y)
        r, sk = _sklearn_fit(ph, Z)
        # ours is a maximum at least as good as sklearn's ...
        assert model.log_likelihood_[i] >= sk["ll"] - 1e-6 * abs(sk["ll"])
        if which == "odd" and sk["ll"] < model.log_likelihood_[i] - 1e-3 * abs(sk["ll"]):
            # ... sklearn may stop in a worse local optimum on these non-periodic windows (one of the
            # three goes to its noise bound); then its optimizer, started at ours, must stay there
            r, sk = _sklearn_fit(ph, Z, start=(model.lam_[i], model.noise_var_[i]))
        assert abs(model.log_likelihood_[i] - sk["ll"]) <= 1e-3 * abs(sk["ll"])
        np.testing.assert_allclose(model.lam_[i], sk["lam"], rtol=1e-2)
        np.testing.assert_allclose(model.noise_var_[i], sk["noise"], rtol=2e-2)
        Xn = np.c_[np.sin(2 * np.pi * pn), np.cos(2 * np.pi * pn)]
        ref = r.predict(Xn) * sc + mu
        assert np.abs(pred[i] - ref).max() < 1e-3 * max(np.abs(Y).max(), 1.0)
        np.testing.assert_allclose(model.predict_one(i, pn), pred[i], atol=1e-12)


def test_signal_variance_matches_sklearn(loop_bars):
    bars = loop_bars[4:6]
    model = gp.BarGP(signal_variance=True).fit([b[0] for b in bars], [b[1] for b in bars])
    for i, (ph, Y) in enumerate(bars):
        _, sk = _sklearn_fit(ph, gp.standardize(Y)[0], signal=True)
        assert model.log_likelihood_[i] >= sk["ll"] - 1e-6 * abs(sk["ll"])
        assert abs(model.log_likelihood_[i] - sk["ll"]) <= 1e-3 * abs(sk["ll"])
        np.testing.assert_allclose(model.signal_var_[i], sk["s2"], rtol=5e-2)
        np.testing.assert_allclose(model.lam_[i], sk["lam"], rtol=3e-2)


def test_fit_matches_gpy_scg(loop_bars, odd_bars):
    GPy = pytest.importorskip("GPy")
    bars = [loop_bars[0], odd_bars[1]]
    model = gp.BarGP(method="exact").fit([b[0] for b in bars], [b[1] for b in bars])
    for i, (ph, Y) in enumerate(bars):
        Z = gp.standardize(Y)[0]
        X = np.c_[np.sin(2 * np.pi * ph), np.cos(2 * np.pi * ph)]
        m = GPy.models.GPRegression(X, Z, GPy.kern.RBF(2, variance=1.0, lengthscale=1 / model.lam_[i] * 1.5))
        m.kern.variance.fix()
        m.likelihood.variance = 0.1
        m.optimize("scg", max_iters=2000)   # the paper's scaled conjugate gradient
        ll = float(m.log_likelihood())
        assert abs(model.log_likelihood_[i] - ll) <= 1e-3 * abs(ll)
        assert model.log_likelihood_[i] >= ll - 1e-6 * abs(ll)
        np.testing.assert_allclose(model.lam_[i], 1 / m.kern.lengthscale.values[0], rtol=1e-2)
        np.testing.assert_allclose(model.noise_var_[i], m.likelihood.variance.values[0], rtol=2e-2)


def test_fft_resampling_close_to_exact(odd_bars):
    ph_list, Y_list = [b[0] for b in odd_bars], [b[1] for b in odd_bars]
    fft = gp.BarGP(method="fft").fit(ph_list, Y_list)
    exact = gp.BarGP(method="exact").fit(ph_list, Y_list)
    assert fft.resampled_.all()
    # the optimum moves little; the curves the models generate nearly coincide
    np.testing.assert_allclose(np.log(fft.lam_), np.log(exact.lam_), atol=0.15)
    pn = np.arange(16) / 16
    err = np.abs(fft.predict(pn) - exact.predict(pn)).max(axis=(1, 2))
    span = np.array([np.ptp(Y, axis=0).max() for Y in Y_list])
    assert np.all(err < 0.1 * span)


def test_resample_equal_steps():
    ph = np.arange(40) / 40 + 0.01
    Y = np.c_[np.sin(2 * np.pi * ph), np.cos(4 * np.pi * ph)]
    grid, Yr = gp.resample_equal_steps(ph, Y)
    np.testing.assert_allclose(grid, ph)
    np.testing.assert_allclose(Yr, Y)
    ph2 = (np.arange(38) + 0.3) / 38.6
    Y2 = np.c_[np.sin(2 * np.pi * ph2), np.cos(4 * np.pi * ph2)]
    grid, Yr = gp.resample_equal_steps(ph2, Y2)
    assert gp_model.is_equally_spaced(grid) and Yr.shape == Y2.shape
    truth = np.c_[np.sin(2 * np.pi * grid), np.cos(4 * np.pi * grid)]
    assert np.abs(Yr - truth).max() < 0.01


def test_predict_from_grid_matches_bar_model(loop_bars):
    P = 16
    ph, Y = loop_bars[2]
    curve = gp.resample_equal_steps(ph, Y, n=P)[1]
    grid = np.arange(P) / P
    model = gp.BarGP().fit([grid], [curve])
    pn = np.linspace(0, 1, 31, endpoint=False)
    out = gp_model.predict_from_grid(curve, model.lam_[0], model.noise_var_[0], pn)
    np.testing.assert_allclose(out, model.predict(pn)[0], atol=1e-9)
    # a fitted bar reproduces its own frames closely
    assert np.abs(gp_model.predict_from_grid(curve, model.lam_[0], model.noise_var_[0], grid) - curve).max() \
        < 0.05 * np.ptp(curve, axis=0).max()


def test_many_bars_of_mixed_lengths_and_still_bar():
    rng = np.random.default_rng(0)
    ph_list, Y_list = [], []
    for b in range(30):
        n = int(rng.integers(40, 64))
        ph = (np.arange(n) + rng.uniform()) / (n + rng.uniform())
        Y = np.c_[np.sin(2 * np.pi * ph + b), np.cos(4 * np.pi * ph)] + 0.05 * rng.normal(size=(n, 2))
        ph_list.append(ph)
        Y_list.append(Y)
    ph_list.append(np.arange(50) / 50)
    Y_list.append(np.ones((50, 2)) * 3.0)          # nothing moves
    for method in ("fft", "exact"):
        m = gp.BarGP(method=method).fit(ph_list, Y_list)
        assert m.lam_.shape == (31,) and np.all(np.isfinite(m.log_likelihood_))
        assert m.scale_[-1] == 1.0
        np.testing.assert_allclose(m.predict([0.1, 0.7], bars=[30])[0], 3.0)
        # a noisy sine is explained as signal: small noise, moderate lambda
        assert np.median(m.noise_var_[:30]) < 0.05


def test_bad_input():
    with pytest.raises(NotFittedError):
        gp.BarGP().predict([0.5])
    with pytest.raises(ParameterError):
        gp.BarGP().fit([np.array([0.1, 0.5, 1.2])], [np.zeros((3, 2))])
    with pytest.raises(ParameterError):
        gp.BarGP().fit([np.array([0.1, 0.5, 0.3])], [np.zeros((3, 2))])
    with pytest.raises(ParameterError):
        gp.BarGP().fit([np.arange(4) / 4], [np.zeros((5, 2))])
    with pytest.raises(ParameterError):
        gp.BarGP(method="nope").fit([np.arange(4) / 4], [np.zeros((4, 2))])
    with pytest.raises(ParameterError):
        gp_model.log_marginal_likelihood(np.array([0.0, 0.1, 0.5]), np.zeros((3, 1)), [0.0, 0.0], "fft")
