import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from gpchoreo.body import quat


def test_multiply_and_rotate_match_scipy():
    rng = np.random.default_rng(0)
    a = Rotation.random(50, random_state=1)
    b = Rotation.random(50, random_state=2)
    ab = quat.multiply(a.as_quat(), b.as_quat())
    ref = (a * b).as_quat()
    assert np.allclose(np.abs(np.sum(ab * ref, axis=-1)), 1.0)
    v = rng.normal(size=(50, 3))
    assert np.allclose(quat.rotate(a.as_quat(), v), a.apply(v))


def test_slerp_matches_scipy_and_takes_short_arc():
    r = Rotation.random(2, random_state=3)
    qa, qb = r.as_quat()
    ts = np.linspace(0, 1, 7)
    ours = quat.slerp(qa, -qb, ts)  # sign of b must not matter
    ref = Slerp([0, 1], r)(ts).as_quat()
    assert np.allclose(np.abs(np.sum(ours * ref, axis=-1)), 1.0, atol=1e-9)


def test_hemisphere_continuous_removes_sign_flips():
    q = Rotation.from_euler("y", np.linspace(0, 3, 40)[:, None]).as_quat()
    flipped = q * np.where(np.arange(40) % 3 == 0, -1, 1)[:, None]
    fixed = quat.hemisphere_continuous(flipped)
    assert np.all(np.sum(fixed[1:] * fixed[:-1], axis=-1) > 0)
