"""Member choice: a new real bar each time, repeats where the music repeats, nearby tempi preferred."""

import copy

import numpy as np
import pytest

from gpchoreo.errors import ParameterError
from gpchoreo.learn.style import load_default_style
from gpchoreo.make.members import MemberOptions, candidates, choose_members, member_keys


@pytest.fixture(scope="module")
def style():
    return load_default_style()


def _big_cluster(style):
    cand = candidates(style)
    return max(cand, key=lambda k: len(cand[k]))


def test_candidates_are_one_per_real_bar(style):
    keys = member_keys(style)
    cand = candidates(style)
    picked = np.concatenate(list(cand.values()))
    for ms in cand.values():                                          # no bar twice (two model fits of a dance)
        assert len({keys[m] for m in ms}) == len(ms)
    assert len({keys[m] for m in picked}) < len(style.member_cluster)
    assert len(picked) > style.n_clusters                           # far more moves than clusters
    for k, ms in cand.items():
        assert np.all(style.member_cluster[ms] == k)


def test_no_member_comes_back_while_fresh_ones_remain(style):
    k = _big_cluster(style)
    n_ident = len(candidates(style)[k])
    n = min(n_ident, 30)
    clusters = np.full(n, k)
    keys = member_keys(style)
    for seed in range(3):
        m = choose_members(style, clusters, np.full(n, 130.0), np.random.default_rng(seed))
        assert np.all(style.member_cluster[m] == k)
        assert len({keys[i] for i in m}) >= 0.9 * n
        lax = choose_members(style, clusters, np.full(n, 130.0), np.random.default_rng(seed),
                             options=MemberOptions(reuse=0.0))
        assert len({keys[i] for i in lax}) < len({keys[i] for i in m})
    # with more bars than members, uses spread evenly (joins and reuse only)
    n = 2 * n_ident + 1
    m = choose_members(style, np.full(n, k), np.full(n, 130.0), np.random.default_rng(0),
                       options=MemberOptions(beat=0.0, tempo=0.0))
    uses = np.unique([keys[i] for i in m], axis=0, return_counts=True)[1]
    assert uses.max() <= 4 and np.mean(uses) < 2.5


def test_same_seed_same_members_and_variety_zero_is_deterministic(style):
    clusters = np.resize(np.arange(style.n_clusters), 24)
    tempo = np.full(24, 120.0)
    a = choose_members(style, clusters, tempo, np.random.default_rng(5))
    b = choose_members(style, clusters, tempo, np.random.default_rng(5))
    c = choose_members(style, clusters, tempo, np.random.default_rng(6))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    z1 = choose_members(style, clusters, tempo, np.random.default_rng(1), variety=0)
    z2 = choose_members(style, clusters, tempo, np.random.default_rng(2), variety=0)
    assert np.array_equal(z1, z2)


def test_repeated_music_plays_fresh_members_of_the_same_families(style):
    # default ("moves"): where the music repeats, same cluster but never the earlier bar's own real bar
    clusters = np.resize(np.arange(min(4, style.n_clusters)), 16)
    repeats = {j: j - 8 for j in range(8, 16)}
    keys = member_keys(style)
    for seed in range(3):
        m = choose_members(style, clusters, np.full(16, 128.0), np.random.default_rng(seed), repeats=repeats)
        assert np.array_equal(style.member_cluster[m[8:]], style.member_cluster[m[:8]])
        assert all(keys[m[j]] != keys[m[i]] for j, i in repeats.items())
    exact = choose_members(style, clusters, np.full(16, 128.0), np.random.default_rng(0), repeats=repeats,
                           repeat_mode="exact")
    assert np.array_equal(exact[8:], exact[:8])
    free = choose_members(style, clusters, np.full(16, 128.0), np.random.default_rng(0))
    assert not np.array_equal(free[8:], free[:8])
    with pytest.raises(ParameterError, match="repeat_mode"):
        choose_members(style, clusters, np.full(16, 128.0), np.random.default_rng(0), repeat_mode="copy")


def test_a_repeat_in_a_two_bar_cluster_plays_the_other_bar(style):
    # A cluster of two real bars, A and B: bar 0 plays one, bar 18 (after 17 bars of another family)
    # either; bar 19 repeats bar 0's music. When bar 18 played the other one, the recency rule would
    # forbid it and the repeat rule forbids bar 0's own: the repeat rule wins and nothing breaks.
    cand = candidates(style)
    keys = member_keys(style)
    small = [k for k, ms in cand.items() if len({keys[m] for m in ms}) == 2]
    if not small:
        pytest.skip("the built-in style has no cluster of exactly two real bars")
    k, other = small[0], _big_cluster(style)
    clusters = np.array([k] + [other] * 17 + [k, k])
    hit = 0
    for seed in range(12):
        m = choose_members(style, clusters, np.full(20, 128.0), np.random.default_rng(seed), repeats={19: 0})
        assert keys[m[19]] != keys[m[0]]
        hit += keys[m[18]] != keys[m[0]]
    assert hit > 0                                     # the conflicting case did occur


def _with_mirror_images(style):
    """The style with the left-right mirror image of every member added to the member's cluster."""
    import dataclasses

    from gpchoreo.body.mirror import mirror_poses

    enc = style.encoder()
    n = len(style.member_cluster)
    both = {name: np.concatenate([getattr(style, name)] * 2)
            for name in ("member_cluster", "member_source", "member_bar", "member_lam", "member_noise_var")}
    return dataclasses.replace(
        style, **both,
        member_curves=np.concatenate([style.member_curves, mirror_poses(enc, style.member_curves)]),
        member_drift=np.concatenate([style.member_drift, mirror_poses(enc, style.member_drift)]),
        member_twin=np.concatenate([np.full(n, -1), np.arange(n)]))


def test_repeated_music_prefers_the_mirror_image_of_the_earlier_member(style):
    s = _with_mirror_images(style)
    keys = member_keys(s)
    clusters = np.resize(np.arange(min(4, s.n_clusters)), 16)
    repeats = {j: j - 8 for j in range(8, 16)}
    m = choose_members(s, clusters, np.full(16, 128.0), np.random.default_rng(0), repeats=repeats)
    twin = [keys[m[j]][:2] == keys[m[i]][:2] and keys[m[j]][2] != keys[m[i]][2] for j, i in repeats.items()]
    assert np.mean(twin) >= 0.75
    plain = choose_members(s, clusters, np.full(16, 128.0), np.random.default_rng(0), repeats=repeats,
                           options=MemberOptions(echo=0.0))
    assert sum(keys[plain[j]][:2] == keys[plain[i]][:2] for j, i in repeats.items()) < sum(twin)


def test_members_learned_near_the_song_tempo_are_preferred(style):
    k = _big_cluster(style)
    tempo = style.member_tempo()[candidates(style)[k]]
    slow = np.median(tempo)
    n = 12
    clusters = np.full(n, k)
    song = np.full(n, float(tempo.min()))
    picked_near = choose_members(style, clusters, song, np.random.default_rng(0), options=MemberOptions(tempo=50))
    picked_any = choose_members(style, clusters, song, np.random.default_rng(0), options=MemberOptions(tempo=0))
    near = np.mean(np.abs(np.log(style.member_tempo()[picked_near] / song)))
    anyt = np.mean(np.abs(np.log(style.member_tempo()[picked_any] / song)))
    assert near < anyt
    assert np.mean(style.member_tempo()[picked_near] <= slow) > 0.5


def test_bad_options_are_refused(style):
    with pytest.raises(ParameterError, match="reuse"):
        MemberOptions(reuse=-1)
    with pytest.raises(ParameterError, match="bar_tempo"):
        choose_members(style, [0, 0], [120.0], np.random.default_rng(0))


def test_a_member_shifted_off_the_beat_scores_worse(style):
    from gpchoreo.make.members import beat_pause_score

    scores = beat_pause_score(style, np.arange(len(style.member_curves)))
    P = style.member_curves.shape[1]
    best = np.argsort(scores)[:10]                     # the members that pause most on their beats
    shifted = np.empty(best.size)
    for i, m in enumerate(best):
        s = copy.deepcopy(style)
        s.member_curves[m] = np.roll(s.member_curves[m], P // 8, axis=0)   # half a beat late in 4/4
        s.member_drift[m] = 0.0
        shifted[i] = beat_pause_score(s, np.array([m]))[0]
    # every one scores worse half a beat off (a move that also pauses on its half-beats only a little)
    assert np.all(shifted > scores[best])
    assert shifted.mean() > 1.5 * scores[best].mean() and scores[best].mean() < 1.0
    # and the chooser prefers the members that pause on their beats
    k = _big_cluster(style)
    n = 8
    on = choose_members(style, np.full(n, k), np.full(n, 130.0), np.random.default_rng(0))
    off = choose_members(style, np.full(n, k), np.full(n, 130.0), np.random.default_rng(0),
                         options=MemberOptions(beat=0.0))
    assert beat_pause_score(style, on).mean() < beat_pause_score(style, off).mean()


def test_relative_join_costs_stop_favouring_small_moves(style):
    """Absolute join costs pick the smallest members of a cluster; read against the moves' size they do not."""
    from gpchoreo.make.members import member_spread, relative_join_scale

    sp = np.array([1.0, 4.0])
    assert np.array_equal(relative_join_scale(sp, sp, 2.0, 0.0), np.ones((2, 2)))
    assert np.allclose(relative_join_scale(sp, sp, 2.0, 1.0), [[0.5, 1.25], [1.25, 2.0]])
    k = _big_cluster(style)
    pool = candidates(style)[k]
    all_spread = member_spread(style, pool).mean()
    n = min(len(pool), 24)
    size = {}
    for power in (0.0, 1.0):
        picked = np.concatenate([choose_members(style, np.full(n, k), np.full(n, 130.0), np.random.default_rng(s),
                                                options=MemberOptions(tempo=0.0, beat=0.0), join_scale=power)
                                 for s in range(3)])
        size[power] = member_spread(style, picked).mean()
    assert size[0.0] < all_spread            # the bias being fixed
    assert size[1.0] > size[0.0]


def test_relative_cluster_join_costs_keep_their_units(style):
    from gpchoreo.make.members import member_join_costs

    for power in (0.0, 0.5):
        c = member_join_costs(style, join_scale=power)
        off = c[~np.eye(style.n_clusters, dtype=bool)]
        assert np.isclose(np.median(off), 1.0) and np.all(c >= 0)
    assert not np.allclose(member_join_costs(style, join_scale=0.5), member_join_costs(style))


def test_join_scale_out_of_range_is_refused():
    from gpchoreo.make.options import DanceOptions

    for bad in (-0.1, float("nan"), 3.0):
        with pytest.raises(ParameterError, match="join_scale"):
            DanceOptions(join_scale=bad)
    assert DanceOptions().join_scale == 0.5
