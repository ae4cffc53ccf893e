import numpy as np
import pytest

from gpchoreo.errors import ParameterError
from gpchoreo.make.sequence import choose_sequence, join_costs, transition_log_prob


def _periodic_renderer(curves):
    """render(k, phases) by nearest sample of periodic curves (K, P, d)."""
    P = curves.shape[1]
    return lambda k, ph: curves[k][np.floor(np.mod(ph, 1.0) * P).astype(int) % P]


def _toy(K=6, seed=0):
    rng = np.random.default_rng(seed)
    curves = rng.normal(size=(K, 16, 5))
    cost = join_costs(_periodic_renderer(curves), K, np.ones(5))
    return cost, transition_log_prob(np.zeros((K, K)))


def _longest_run(seq):
    best = run = 1
    for a, b in zip(seq[:-1], seq[1:]):
        run = run + 1 if a == b else 1
        best = max(best, run)
    return best


def test_join_costs_zero_on_diagonal_and_symmetric():
    cost, _ = _toy()
    assert np.allclose(np.diag(cost), 0)
    assert np.allclose(cost, cost.T)
    off = cost[~np.eye(len(cost), dtype=bool)]
    assert np.isclose(np.median(off), 1.0)


def test_join_costs_ignore_quaternion_sign_but_not_half_turns():
    from scipy.spatial.transform import Rotation
    P = 16
    base = Rotation.from_euler("y", np.linspace(0, 0.3, P)[:, None]).as_quat()     # (P, 4)
    half = Rotation.from_euler("y", np.linspace(0, 0.3, P)[:, None] + np.pi).as_quat()
    small = Rotation.from_euler("y", np.linspace(0, 0.3, P)[:, None] + 0.2).as_quat()
    curves = np.stack([base, -base, half, small])                                  # (4, P, 4)
    cost = join_costs(_periodic_renderer(curves), 4, np.ones(4), quat_groups=np.array([[0, 1, 2, 3]]))
    assert cost[0, 1] < 1e-12                 # the same rotations with the other sign
    assert cost[0, 2] > 20 * cost[0, 3] > 0   # half a turn costs far more than 11 degrees


def test_same_seed_same_sequence_and_different_seed_differs():
    cost, lt = _toy()
    a = choose_sequence(60, cost, lt, np.random.default_rng(3))
    b = choose_sequence(60, cost, lt, np.random.default_rng(3))
    c = choose_sequence(60, cost, lt, np.random.default_rng(4))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_repeat_limit_holds_even_when_staying_is_cheapest():
    cost, lt = _toy()
    lt = lt + 10 * np.eye(len(cost))  # evidence strongly favours repeating
    for seed in range(5):
        seq = choose_sequence(80, cost, lt, np.random.default_rng(seed), variety=0.3, max_repeat=2)
        assert _longest_run(seq) <= 2


def test_pins_are_honoured_and_may_exceed_repeat_limit():
    cost, lt = _toy()
    pins = {10: 3, 11: 3, 12: 3, 13: 3, 40: 0}
    seq = choose_sequence(50, cost, lt, np.random.default_rng(1), pins=pins, max_repeat=2)
    for b, c in pins.items():
        assert seq[b] == c
    # outside the pinned run the limit still holds
    assert _longest_run(seq[14:40]) <= 2


def test_zero_variety_prefers_cheap_joins():
    K = 5
    cost = np.full((K, K), 5.0)
    np.fill_diagonal(cost, 0)
    for i in range(K):
        cost[i, (i + 1) % K] = 0.01   # a cheap cycle 0->1->2->3->4->0
    lt = np.zeros((K, K))
    seq = choose_sequence(30, cost, lt, np.random.default_rng(0), variety=0.0, max_repeat=1)
    steps = (seq[1:] - seq[:-1]) % K
    assert np.all(steps == 1)


def test_bad_pins_are_clear_errors():
    cost, lt = _toy()
    with pytest.raises(ParameterError, match="bars 0..9"):
        choose_sequence(10, cost, lt, np.random.default_rng(0), pins={10: 1})
    with pytest.raises(ParameterError, match="clusters 0..5"):
        choose_sequence(10, cost, lt, np.random.default_rng(0), pins={2: 6})
