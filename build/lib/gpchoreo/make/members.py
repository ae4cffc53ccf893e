"""Choosing one member (a real bar's GP) per bar, inside the clusters the sequence chose.

The cluster sequence (:mod:`gpchoreo.make.sequence`) picks each bar's move family; this module
picks which of the family's real bars plays there, jointly over the song:

- **joins**: how far apart the end of one member and the lead-in of the next are during the
  blended beat (as :func:`gpchoreo.make.sequence.join_costs`, between members), with both neighbours;
- **reuse**: playing a member (one bar of one dance, as danced or mirrored) again costs
  ``reuse · (floor + exp(-gap / recency))`` per earlier use ``gap`` bars back, so a recent reuse
  costs most and no member comes back while fresh ones are at hand;
- **tempo**: a member learned far from the song's tempo is slowed down or sped up to fit the bar,
  which drains or hurries it; it costs ``tempo · log2(member tempo / bar tempo)²``;
- **beat**: a member that moves fastest on its own beats (cut from a dance whose bar grid was off by half
  a beat, or a move that does not stop on the beat) costs ``beat · (speed on the beats / mean speed)``
  (:func:`beat_pause_score`), so the dance keeps stopping on the song's beats;
- **repeats**: where the music repeats an earlier bar (:func:`gpchoreo.music.structure.repeated_bars`),
  the bar is in the earlier bar's cluster (the sequence arranges that) and, by default
  (``repeat_mode="moves"``), plays a *fresh* member of it: never the earlier bar's own member, and
  preferably its mirror image (``echo``) when the style has mirrored bars. Real dances repeat a chorus's
  moves, yet almost none of their bars is a near copy of another; playing the earlier member again
  made 54-75 % of a pop or ballroom song's bars copies. ``repeat_mode="exact"`` plays exactly the
  earlier bar's member.

The chain over members is sampled like the cluster sequence: backward messages over join and
tempo costs (log-sum-exp, or max when ``variety`` is 0), then a forward pass that samples each
bar given the previous one and adds the reuse cost of the members already played (the reuse
term depends on the whole history, so it enters on the way forward). Seeded, deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import logsumexp

from ..errors import ParameterError


@dataclass(frozen=True)
class MemberOptions:
    """Weights of the member choice (costs are in units of a median join).

    Attributes
    ----------
    join : float
        Weight of the join cost with each neighbour.
    reuse : float
        Cost of playing a member again (times ``floor + exp(-gap / recency)``).
    recency : float
        Bars over which a reuse fades from costly to ``floor``.
    floor : float
        Share of the reuse cost that never fades.
    tempo : float
        Weight of ``log2(member tempo / bar tempo)²``.
    beat : float
        Weight of :func:`beat_pause_score`: members that slow down on their beats are preferred.
    echo : float
        Where the music repeats (``repeat_mode="moves"``): bonus for playing the mirror image of the
        member the earlier bar played, when the cluster has it (a dancer answering a move with its
        mirror); in units of a median join, like the costs.
    habit : float
        Weight of the style's habits (:class:`gpchoreo.make.stage.Habits`: how often its dancers turn away
        from the front, how deep they crouch): where the bars chosen so far turned or crouched less than the
        style's dancers, members that do more are preferred, and the other way round (bonus ``habit`` x the
        standardised shortfall x the member's standardised difference from the style's mean).
    habit_memory : float
        Bars over which the running mean of the chosen bars' habits fades (an exponential memory).
    """

    join: float = 3.0
    reuse: float = 3.0
    recency: float = 16.0
    floor: float = 0.25
    tempo: float = 4.0
    beat: float = 6.0
    echo: float = 10.0
    habit: float = 8.0
    habit_memory: float = 8.0

    def __post_init__(self):
        for name in ("join", "reuse", "recency", "floor", "tempo", "beat", "echo", "habit", "habit_memory"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ParameterError(f"member option {name} must be a number >= 0, got {v}")
        if self.recency <= 0:
            raise ParameterError(f"member option recency must be > 0, got {self.recency}")


def member_keys(style) -> list[tuple]:
    """Identity of each member: (dance id, bar index, mirrored).

    Two model fits of one dance (same ``dance_id``) give the same bar twice; they are one move.
    """
    dance = [s.get("dance_id", s.get("path", "")) for s in style.metadata.get("sources", [])]
    return [(dance[int(s)] if int(s) < len(dance) else int(s), int(b), int(m))
            for s, b, m in zip(style.member_source, style.member_bar, style.member_mirrored)]


def candidates(style) -> dict[int, np.ndarray]:
    """Per cluster, the members that may play it: one per identity (:func:`member_keys`), shape (n_k,).

    A bar's two model fits may fall into different clusters; each cluster keeps its first. Playing
    either counts as playing that bar for the reuse cost.
    """
    keys = member_keys(style)
    seen: set = set()
    out: dict[int, list] = {k: [] for k in range(style.n_clusters)}
    for m, k in enumerate(style.member_cluster):
        if (int(k), keys[m]) not in seen:
            seen.add((int(k), keys[m]))
            out[int(k)].append(m)
    return {k: np.asarray(v, dtype=np.int64) for k, v in out.items()}


def join_features(style, members: np.ndarray, blend_fraction: float, n_samples: int = 8):
    """Scaled poses of each member at the end of its bar and leading into its downbeat.

    Returns
    -------
    ends, leads : ndarray, shape (n_members, n_samples * d)
        Poses at phases ``1 - f + f (i + ½) / n`` (the blended last beat) and those phases minus one,
        divided by the style's feature scale (quaternion components share one pooled scale), with
        each bone's quaternion on the hemisphere of the style's neutral pose, so that the squared
        distance of two rows is the join cost of :func:`gpchoreo.make.sequence.join_costs`.
    """
    from ..body import pose_ops

    render = style.member_renderer()
    ph = 1.0 - blend_fraction + blend_fraction * (np.arange(n_samples) + 0.5) / n_samples
    both = np.stack([render(int(m), np.r_[ph, ph - 1.0]) for m in members])   # one call per member
    ends, leads = both[:, :n_samples], both[:, n_samples:]                  # (n, w, d) each
    g = pose_ops.quat_groups(style.encoder())
    sc = pose_ops.pooled_scale(style.feature_scale, g)
    if len(g):
        ref = style.neutral_pose()[g]                                   # (nb, 4)
        for x in (ends, leads):
            q = x[..., g]
            x[..., g] = np.where(np.sum(q * ref, axis=-1, keepdims=True) < 0, -q, q)
    n = len(members)
    return (ends / sc).reshape(n, -1), (leads / sc).reshape(n, -1)


def beat_pause_score(style, members: np.ndarray, beats_per_bar: int = 4) -> np.ndarray:
    """How fast each member moves on its beats relative to its mean speed, shape (n,); lower = pauses on the beat.

    Speed is the norm of the central phase difference of the member's scaled curve (drift included) on the
    canonical phases; the beats are the phases ``k / beats_per_bar``. Dancers hit the beat by stopping on it,
    so a member that moves fastest on its beats was likely cut from a grid whose bar phase was wrong.
    """
    c = style.member_curves[members] / style.feature_scale                    # (n, P, d)
    P = c.shape[1]
    drift = (style.member_drift[members] / style.feature_scale)[:, None, :] / P
    v = 0.5 * (np.roll(c, -1, axis=1) - np.roll(c, 1, axis=1)) + drift
    speed = np.linalg.norm(v, axis=2)                                          # (n, P)
    on_beat = (np.arange(beats_per_bar) * P) // beats_per_bar
    return speed[:, on_beat].mean(axis=1) / np.maximum(speed.mean(axis=1), 1e-12)


def member_spread(style, members: np.ndarray) -> np.ndarray:
    """How far each member's scaled poses range over its bar: mean squared deviation from its mean, shape (n,).

    In the units of the join costs (:func:`join_features`' scaled poses, quaternion components on one
    pooled scale), so that a join's cost can be read relative to the size of the two moves it joins.
    """
    from ..body import pose_ops

    c = np.asarray(style.member_curves[np.asarray(members, dtype=np.int64)], dtype=np.float64)   # (n, P, d)
    x = c / pose_ops.pooled_scale(style.feature_scale, pose_ops.quat_groups(style.encoder()))
    return np.mean((x - x.mean(axis=1, keepdims=True)) ** 2, axis=(1, 2))


def relative_join_scale(spread_a: np.ndarray, spread_b: np.ndarray, median: float, power: float) -> np.ndarray:
    """Divisor of the join cost of every pair, shape (len(a), len(b)): ``(mean spread of the pair / median) ** power``.

    A join's cost is the squared pose distance over the blended beat; between two big moves it is large
    for no fault of the join, as the moves themselves sweep far in a beat, and with absolute costs the
    choice drifts to small moves (a generated dance moved 18 % less than its training bars through the
    cluster choice and 11 % more through the member choice; docs/variety.md). ``power = 1``
    scores the join against the size of the moves it joins (as the joins metric scores joins against
    the inside of the bars); 0 is the absolute cost.
    """
    if power == 0:
        return np.ones((len(spread_a), len(spread_b)))
    m = median if median > 0 else 1.0
    pair = 0.5 * (np.asarray(spread_a)[:, None] + np.asarray(spread_b)[None, :]) / m
    return np.maximum(pair, 1e-6) ** power


def _sq_dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Mean squared difference of every row of a with every row of b, shape (len(a), len(b))."""
    d2 = (np.sum(a * a, 1)[:, None] + np.sum(b * b, 1)[None, :] - 2.0 * a @ b.T) / a.shape[1]
    return np.clip(d2, 0.0, None)


def member_join_costs(style, blend_fraction: float = 0.25, quantile: float = 0.1,
                      join_scale: float = 0.0) -> np.ndarray:
    """Cost of following cluster i with cluster j when members play them, shape (K, K).

    The ``quantile`` of the join costs between the members of i and the members of j: a pair of
    clusters joins well when some of their members do, since :func:`choose_members` then picks
    those. Normalised so that the median off-diagonal cost is 1, as
    :func:`gpchoreo.make.sequence.join_costs`. ``join_scale``: each member pair's cost is divided by
    :func:`relative_join_scale` with this power first (0: absolute costs).
    """
    cand = candidates(style)
    K = style.n_clusters
    pool = np.concatenate([cand[k] for k in range(K)])
    owner = np.concatenate([np.full(len(cand[k]), k) for k in range(K)])
    ends, leads = join_features(style, pool, blend_fraction)
    c = _sq_dist(ends, leads)
    if join_scale > 0:
        sp = member_spread(style, pool)
        c = c / relative_join_scale(sp, sp, float(np.median(sp)), join_scale)
    cost = np.zeros((K, K))
    for i in range(K):
        ri = owner == i
        for j in range(K):
            cost[i, j] = np.quantile(c[np.ix_(ri, owner == j)], quantile)
    off = cost[~np.eye(K, dtype=bool)]
    med = float(np.median(off)) if off.size else 1.0
    return cost / (med if med > 0 else 1.0)


def choose_members(style, clusters, bar_tempo, rng: np.random.Generator, variety: float = 1.0,
                   repeats: dict | None = None, options: MemberOptions | None = None,
                   blend_fraction: float = 0.25, repeat_mode: str = "moves",
                   join_scale: float = 0.0, stage=None, habits=None) -> np.ndarray:
    """One member per bar, from the bar's cluster.

    Parameters
    ----------
    style : Style
    clusters : array_like of int, shape (n_bars,)
        Each bar's cluster (:func:`gpchoreo.make.sequence.choose_sequence`).
    bar_tempo : array_like, shape (n_bars,)
        Tempo of each song bar, BPM.
    rng : numpy.random.Generator
        The only randomness.
    variety : float
        Temperature >= 0 (0: the best-scoring choice).
    repeats : dict of int -> int, optional
        Bar j -> earlier bar i whose music it repeats (honoured when both have the same cluster, as
        :func:`gpchoreo.make.synth.synthesize` arranges).
    options : MemberOptions, optional
    blend_fraction : float
        Share of the bar that is blended into the next (1 / beats per bar).
    repeat_mode : {"moves", "exact"}
        ``"moves"``: a repeated bar plays any member of its cluster but the earlier bar's own, its
        mirror image preferred (``options.echo``); ``"exact"``: the earlier bar's member.
    join_scale : float
        Power of :func:`relative_join_scale`: join costs read against the size of the two moves
        (1) or absolute (0).
    stage : StageLimits, optional
        Keep the dancer on this stage (:mod:`gpchoreo.make.stage`): the path of the members' own travel is
        followed bar by bar, and a member whose travel would end its bar near or past an edge costs
        :meth:`StageLimits.cost` (None: travel is not looked at).
    habits : Habits, optional
        Steer the chosen bars' turned-away share and crouch depth toward the style's dancers'
        (``options.habit``; None: not looked at).

    Returns
    -------
    ndarray of int, shape (n_bars,)
        Indices into the style's members.
    """
    opt = options or MemberOptions()
    clusters = np.asarray(clusters, dtype=np.int64)
    n_bars = len(clusters)
    if n_bars == 0:
        return np.zeros(0, dtype=np.int64)
    bar_tempo = np.asarray(bar_tempo, dtype=np.float64)
    if bar_tempo.shape != (n_bars,) or not np.all(bar_tempo > 0):
        raise ParameterError(f"bar_tempo must be {n_bars} positive BPM values")
    if variety < 0:
        raise ParameterError(f"variety must be >= 0, got {variety}")
    if repeat_mode not in ("moves", "exact"):
        raise ParameterError(f"repeat_mode must be 'moves' or 'exact', got {repeat_mode!r}")
    cand = candidates(style)
    for k in np.unique(clusters):
        if len(cand.get(int(k), ())) == 0:
            raise ParameterError(f"cluster {k} has no member to play")
    used_k = np.unique(clusters)
    pool = np.concatenate([cand[int(k)] for k in used_k])
    ends, leads = join_features(style, pool, blend_fraction)
    row = {int(m): i for i, m in enumerate(pool)}
    # Join costs in units of the median join between members of the pool (as the cluster costs).
    sample = np.linspace(0, len(pool) - 1, min(len(pool), 256)).astype(np.int64)
    spread = member_spread(style, pool)
    spread_med = float(np.median(spread))

    def join(ra, rb):
        """Join cost of every member row of ra followed by every one of rb, shape (len(ra), len(rb))."""
        return _sq_dist(ends[ra], leads[rb]) / relative_join_scale(spread[ra], spread[rb], spread_med, join_scale)

    med = float(np.median(join(sample, sample)))
    med = med if med > 0 else 1.0
    keys = member_keys(style)
    key_id = {k: i for i, k in enumerate(dict.fromkeys(keys))}
    ident = np.array([key_id[keys[int(m)]] for m in pool])
    log_tempo = np.log2(np.maximum(style.member_tempo()[pool], 1e-3))

    temp = max(variety, 1e-3)
    echoes = {int(j): int(i) for j, i in (repeats or {}).items()
              if 0 <= int(i) < int(j) < n_bars and clusters[int(i)] == clusters[int(j)]}
    copies = echoes if repeat_mode == "exact" else {}
    if repeat_mode == "moves" and echoes:
        # the mirror image of each member (same dance and bar, the other side), where the style has it
        twin_of = {(k[0], k[1], 1 - k[2]): key_id[k] for k in key_id}
        mirror_id = np.array([twin_of.get(keys[int(m)], -1) for m in pool])

    def members_of(t):
        return np.array([row[int(m)] for m in cand[int(clusters[t])]])

    rows = [members_of(t) for t in range(n_bars)]
    pause = opt.beat * beat_pause_score(style, pool) if opt.beat > 0 else np.zeros(len(pool))
    unary = [opt.tempo * (log_tempo[r] - np.log2(bar_tempo[t])) ** 2 + pause[r] for t, r in enumerate(rows)]

    def pair_cost(ra, rb):
        c = opt.join * join(ra, rb) / med
        same = ident[ra][:, None] == ident[rb][None, :]           # one bar played twice in a row
        return c + same * opt.reuse * (opt.floor + np.exp(-1.0 / opt.recency))

    reduce = (lambda x, axis: np.max(x, axis=axis)) if variety == 0 else logsumexp
    beta = [None] * n_bars
    beta[-1] = np.zeros(len(rows[-1]))
    pair = {}   # a song plays the same cluster pairs many times: each pair's member costs once
    for t in range(n_bars - 2, -1, -1):
        key = (int(clusters[t]), int(clusters[t + 1]))
        if key not in pair:
            pair[key] = pair_cost(rows[t], rows[t + 1])
        s = (-pair[key] - unary[t + 1][None, :]) / temp + beta[t + 1][None, :]
        beta[t] = reduce(s, axis=1)

    chosen = np.empty(n_bars, dtype=np.int64)          # rows into pool
    last_use: dict[int, list] = {}
    walk = _stage_walk(style, pool, stage)
    steer = _HabitSteer(habits, pool, opt) if habits is not None and opt.habit > 0 else None
    for t in range(n_bars):
        r = rows[t]
        if t in copies:
            chosen[t] = chosen[copies[t]]
            for follow in (walk, steer):      # the path and the habits go on through a copied bar too
                if follow is not None:
                    follow.step(chosen[t])
            continue
        score = -unary[t] / temp
        if t > 0:
            score = score - opt.join * join([chosen[t - 1]], r)[0] / med / temp
        nxt = t + 1
        if nxt in copies and copies[nxt] < t:          # the next bar is already known: join it exactly
            score = score - opt.join * join(r, [chosen[copies[nxt]]])[:, 0] / med / temp
        elif nxt in copies and copies[nxt] == t:       # the next bar repeats this one
            score = score - opt.join * np.mean((ends[r] - leads[r]) ** 2, axis=1) / np.diagonal(
                relative_join_scale(spread[r], spread[r], spread_med, join_scale)) / med / temp
        elif nxt < n_bars:
            score = score + beta[t]
        pen = np.zeros(len(r))
        for i, c in enumerate(ident[r]):
            gaps = t - np.asarray(last_use.get(int(c), []), dtype=np.float64)
            if gaps.size:
                pen[i] = opt.reuse * np.sum(opt.floor + np.exp(-gaps / opt.recency))
        score = score - pen / temp
        if steer is not None:
            score = score + steer.bonus(r) / temp
        if t in echoes:
            # the music repeats bar `src`: same family, but not the same real bar; its mirror if at hand
            src = chosen[echoes[t]]
            score = score + opt.echo * (ident[r] == mirror_id[src]) / temp
            if np.any(ident[r] != ident[src]):
                score = np.where(ident[r] == ident[src], -np.inf, score)
        # the soft cost alone lets a good join bring a bar back within a few bars (the join weighs
        # 3x); while the cluster has members not played for `recency` bars, play one of those
        recent = np.array([bool(last_use.get(int(c))) and t - last_use[int(c)][-1] < opt.recency
                           for c in ident[r]])
        allowed = np.isfinite(score)
        if opt.reuse > 0 and np.any(recent & allowed) and np.any(~recent & allowed):
            score = np.where(recent, -np.inf, score)
        if walk is not None:
            cost = walk.cost(r)
            # past the stage's edge only where every candidate left would go there (the least far then)
            fits = np.isfinite(score) & np.isfinite(cost)
            score = score - (np.where(fits, cost, np.inf) if fits.any() else walk.overshoot(r)) / temp
        if variety > 0:
            p = np.exp(score - score.max())
            pick = int(rng.choice(len(r), p=p / p.sum()))
        else:
            pick = int(np.argmax(score))
        chosen[t] = r[pick]
        last_use.setdefault(int(ident[chosen[t]]), []).append(t)
        if walk is not None:
            walk.step(chosen[t])
        if steer is not None:
            steer.step(chosen[t])
    return pool[chosen]


class _HabitSteer:
    """The running mean of the chosen bars' habits and the bonus that pulls it toward the style's."""

    def __init__(self, habits, pool: np.ndarray, opt):
        self.z = (np.asarray(habits.features)[pool] - habits.target) / habits.scale    # (len(pool), k)
        self.weight = opt.habit
        self.keep = np.exp(-1.0 / opt.habit_memory)
        self.mean = np.zeros(self.z.shape[1])      # standardised: 0 = on the style's target

    def bonus(self, rows: np.ndarray) -> np.ndarray:
        return -self.weight * (self.z[rows] @ self.mean)

    def step(self, row: int) -> None:
        self.mean = self.keep * self.mean + (1.0 - self.keep) * self.z[row]


class _StageWalk:
    """Where the centre stands at each downbeat while members are chosen, and what each candidate would cost."""

    def __init__(self, travel: np.ndarray, stage):
        self.travel = travel        # (len(pool), 2) each pool member's centre travel (x, z)
        self.stage = stage
        self.at = np.zeros(2)

    def cost(self, rows: np.ndarray) -> np.ndarray:
        return self.stage.cost(self.at[None, :] + self.travel[rows])

    def overshoot(self, rows: np.ndarray) -> np.ndarray:
        """How far each candidate would end past the stage's edge, units (where all of them would)."""
        return np.sum(np.maximum(np.abs(self.at[None, :] + self.travel[rows]) - self.stage.inside, 0.0), axis=-1)

    def step(self, row: int) -> None:
        self.at = self.at + self.travel[row]


def _stage_walk(style, pool: np.ndarray, stage) -> "_StageWalk | None":
    if stage is None:
        return None
    from .stage import center_columns

    cc = center_columns(style.encoder())
    if cc is None:
        return None
    return _StageWalk(np.asarray(style.member_travel, dtype=np.float64)[pool][:, list(cc)], stage)
