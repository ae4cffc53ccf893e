"""Learning a Style from a corpus: grids, bars, one GP per bar, X-means over the bar models.

The steps follow Fukayama & Goto (2014): every full bar of every dance gets a GP mapping the
circular beat trajectory to poses (:mod:`gpchoreo.learn.gp`); each bar model is represented by the
poses it generates on a fixed phase grid; X-means with BIC (:mod:`gpchoreo.learn.cluster`) groups them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..body import pose_ops
from .bars import Bar, segment_bars
from .corpus import CorpusEntry
from .grids import MAX_SONG_LAG, check_song_offset, grid_for_entry  # noqa: F401 (callers import them from here too)
from ..errors import GpchoreoError, ParameterError
from ..io.progress import progress
from .style import Style

#: Phases per bar on which bar models are compared and cluster curves stored.
N_PHASES = 32
#: Bars whose model moves less than this fraction of the median bar's are dropped as still.
STILL_FRACTION = 0.1
#: The "sharp" representative is chosen among members moving at least this quantile of their cluster.
SHARP_QUANTILE = 0.25
#: Bar models whose quaternion curves come closer than this to zero are dropped (see train_style).
MIN_QUAT_NORM = 0.5


@dataclass
class TrainReport:
    """What happened to each input: used (with bars) or left out (with the reason)."""

    used: list = field(default_factory=list)      # (path, n_bars, tempo_bpm, grid_source)
    left_out: list = field(default_factory=list)  # (path, reason)
    warnings: list = field(default_factory=list)  # (path, message): e.g. a song offset the dance contradicts
    n_bars: int = 0
    n_still: int = 0
    n_unfaithful: int = 0
    n_clusters: int = 0
    n_mirrored: int = 0
    seconds: float = 0.0

    def summary(self) -> str:
        lines = [f"dances used: {len(self.used)}, left out: {len(self.left_out)}"]
        for path, n, bpm, src in self.used:
            lines.append(f"  used  {path}: {n} bars at {bpm:.1f} BPM (grid from {src})")
        for path, why in self.left_out:
            lines.append(f"  left out  {path}: {why}")
        for path, why in self.warnings:
            lines.append(f"  warning  {path}: {why}")
        mirrored = f", {self.n_mirrored} of them mirror images" if self.n_mirrored else ""
        lines.append(f"bars: {self.n_bars}{mirrored} (dropped {self.n_still} still bars and {self.n_unfaithful} whose "
                     f"turns a bar model cannot follow), clusters: {self.n_clusters}, time: {self.seconds:.1f} s")
        return "\n".join(lines)


def corpus_bars(entries, encoder, report: TrainReport):
    """Load every entry and cut it into bars; failures are reported in ``report`` and skipped.

    Returns
    -------
    bars : list of Bar
        Every moving full bar of every usable motion, in corpus order.
    owners : ndarray of int, shape (n_bars,)
        Index into ``sources`` of each bar's motion.
    tempos : list of float
        Tempo (BPM) of each usable motion.
    sources : list of dict
        Per usable motion: ``path`` (file name), ``dance_id``, ``grid`` (where its grid came from),
        ``tempo_bpm`` and credits.
    """
    from ..body.motion import load_motion

    all_bars: list[Bar] = []
    owners: list[int] = []
    tempos: list[float] = []
    sources: list[dict] = []
    for entry in progress(entries, desc="reading dances", unit="dance"):
        try:
            motion = load_motion(entry.motion)
            grid, src = grid_for_entry(entry, motion)
            poses = encoder.transform(motion)  # folds 全ての親/グルーブ into センター/足ＩＫ
            bars, n_still = segment_bars(poses, motion.fps, grid, encoder.bar_normalise)
        except GpchoreoError as exc:
            report.left_out.append((str(entry.motion), str(exc)))
            continue
        if not bars:
            report.left_out.append((str(entry.motion), "no full bar with movement on its beat grid"))
            continue
        if src in ("audio", "beats file"):
            note = check_song_offset(entry, motion, grid)
            if note:
                report.warnings.append((str(entry.motion), note))
        si = len(sources)
        sources.append({"path": entry.motion.name, "dance_id": entry.dance_id, "grid": src,
                        "tempo_bpm": round(float(grid.tempo), 3), **entry.credit})
        all_bars.extend(bars)
        owners.extend([si] * len(bars))
        tempos.append(float(grid.tempo))
        report.used.append((str(entry.motion), len(bars), float(grid.tempo), src))
        report.n_still += n_still
    return all_bars, np.asarray(owners, dtype=np.int64), tempos, sources


def _sources(entries, models, report: TrainReport):
    """The report's lines and the style's sources from per-motion results, in corpus order.

    Returns
    -------
    owners : ndarray of int, shape (n_bars,)
        Index into ``sources`` of each bar's motion.
    tempos : list of float
    sources : list of dict
        Per usable motion: ``path`` (file name), ``dance_id``, ``grid``, ``tempo_bpm``, credits and ``stage``.
    used : list of MotionBars
    """
    from .motion_bars import LeftOut

    owners, tempos, sources, used = [], [], [], []
    for entry, m in zip(entries, models):
        if isinstance(m, LeftOut):
            report.left_out.append((str(entry.motion), m.reason))
            continue
        if m.warning:
            report.warnings.append((str(entry.motion), m.warning))
        owners.extend([len(sources)] * len(m.curves))
        sources.append({"path": entry.motion.name, "dance_id": entry.dance_id, "grid": m.grid_source,
                        "tempo_bpm": round(float(m.tempo), 3), **entry.credit, "stage": m.stage})
        tempos.append(float(m.tempo))
        used.append(m)
        report.used.append((str(entry.motion), len(m.curves), float(m.tempo), m.grid_source))
        report.n_still += m.n_still
    return np.asarray(owners, dtype=np.int64), tempos, sources, used


def drift_columns(encoder) -> np.ndarray:
    """Pose columns that get a drift term: all but the horizontal (X, Z) positions.

    Horizontal positions are relative to the bar's own centre and stay periodic, so a generated
    dancer keeps to their spot instead of walking off the stage bar after bar.
    """
    return np.array([not (kind == "pos" and comp in ("x", "z")) for _, kind, comp in encoder.columns_])


def bar_drift(bar, columns: np.ndarray) -> np.ndarray:
    """The drift of a bar per cycle, shape (d,): its pose change from downbeat to next downbeat.

    A bar flows into the next one, so it does not end where it started. Removing
    ``drift · (φ - 1/2)`` leaves poses that return to their start at φ = 1, so the GP's circular
    trajectory meets no seam at the downbeat; the drift is added back when the bar is rendered.
    Columns where ``columns`` is False (horizontal positions) get 0.
    """
    return np.where(columns, bar.change, 0.0)


def _activity(c: np.ndarray) -> np.ndarray:
    """How much each bar model moves: the mean step between neighbouring phases (the cycle wraps) of curves
    already scaled per dimension (so positions and rotations count alike), (N, P, d) -> (N,).

    The same sums as ``norm(roll(c, -1, axis=1) - c, axis=-1)`` (numpy's norm is ``sqrt(add.reduce(x * x))``
    along one axis), without the rolled copy and the norm's temporaries: at the paper's scale these were
    1.4 s of the clustering's serial time.
    """
    step = np.empty_like(c)
    np.subtract(c[:, 1:], c[:, :-1], out=step[:, :-1])
    np.subtract(c[:, :1], c[:, -1:], out=step[:, -1:])
    np.multiply(step, step, out=step)
    return np.mean(np.sqrt(np.add.reduce(step, axis=-1)), axis=1)


def _min_quat_norm(curves: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """Smallest norm of any bone's quaternion at any phase of each bar model, (N, P, d) -> (N,).

    The same numbers as ``norm(curves[..., groups], axis=-1).min(axis=(1, 2))``: the squares are summed in
    the order numpy's norm sums them (x, y, z, then w) and the square root, which keeps order, is taken of
    the minimum only. Without the fancy-indexed copy (fresh pages, most of the cost) and the square roots
    of every phase, the 6,172 bar models of four times the shared corpus take 0.07 s instead of 0.37 s
    (first call in a fresh process, as in training).
    """
    sq = np.square(curves[..., groups[:, 0]])
    for k in (1, 2, 3):
        sq += np.square(curves[..., groups[:, k]])
    return np.sqrt(sq.min(axis=(1, 2)))


#: Up to this size of the eigenproblem (bars or curve samples, the fewer) the principal axes are exact;
#: beyond it they come from a randomised subspace iteration (see :func:`_pca`).
PCA_EXACT_SIZE = 3000
#: X-means runs on a seeded sample of at most this many bars; the others join their nearest cluster.
CLUSTER_SAMPLE = 20_000


def _pca(X: np.ndarray, var_kept: float = 0.95, max_components: int = 48) -> np.ndarray:
    """Scores of the rows of X on the principal axes that keep ``var_kept`` of the variance.

    Only the ``max_components`` leading axes are ever kept, so only they are computed; the total
    variance is the trace. When the smaller of the Gram matrix ``Xc Xcᵀ`` and the covariance ``Xcᵀ Xc``
    has at most :data:`PCA_EXACT_SIZE` rows: its leading eigenpairs (LAPACK's MRRR driver), which give
    the scores of an SVD of the centred data. Beyond it (more than 3,000 bars of more than 3,000 curve
    samples): a seeded randomised subspace iteration (Halko, Martinsson & Tropp 2011: 96 extra
    directions, four power iterations; with 16 the 48th axis was off by a third of its spread on the
    shared corpus and X-means found other clusters, ARI 0.72; with 96 the same 50), O(N D k) instead of
    O(min(N, D)³); ``benchmarks/train.py`` measures what it costs against the exact axes.

    Parameters
    ----------
    X : ndarray, shape (N, D)

    Returns
    -------
    ndarray, shape (N, k)
    """
    import scipy.linalg

    Xc = X - X.mean(axis=0)
    N, D = Xc.shape
    total = max(float(np.einsum("ij,ij->", Xc, Xc)), 1e-300)
    m = min(max_components, N, D)
    if min(N, D) <= PCA_EXACT_SIZE:
        gram = N <= D
        from .compute import all_blas_threads
        with all_blas_threads():      # the product's bytes do not depend on its thread count (see there)
            M = Xc @ Xc.T if gram else Xc.T @ Xc
        n = M.shape[0]
        evals, evecs = scipy.linalg.eigh(M, subset_by_index=[n - m, n - 1], driver="evr")
        evals, evecs = np.clip(evals[::-1], 0.0, None), evecs[:, ::-1]
        scores = evecs * np.sqrt(evals) if gram else Xc @ evecs
    else:
        scores, evals = _randomised_scores(Xc, m)
    ratio = np.cumsum(evals) / total
    k = int(min(m, np.searchsorted(ratio, var_kept) + 1))
    return scores[:, :k]


def _randomised_scores(Xc: np.ndarray, m: int, oversample: int = 96, power: int = 4):
    """Leading ``m`` principal scores (N, m) and variances (m,) of centred ``Xc`` by subspace iteration."""
    N, D = Xc.shape
    rng = np.random.default_rng(0)
    Q = np.linalg.qr(Xc @ rng.standard_normal((D, min(D, m + oversample))))[0]
    for _ in range(power):
        Q = np.linalg.qr(Xc @ (Xc.T @ Q))[0]
    U, s, _ = np.linalg.svd(Q.T @ Xc, full_matrices=False)
    return (Q @ U[:, :m]) * s[:m], s[:m] ** 2


def _cluster(reduced: np.ndarray, max_clusters: int, seed: int):
    """Labels (N,) from X-means, and the fitted XMeans; on a seeded sample when N > CLUSTER_SAMPLE.

    A corpus beyond :data:`CLUSTER_SAMPLE` bars (ten times the paper's) is clustered on a seeded
    sample; every other bar joins its nearest cluster centre in the same space.
    """
    from .cluster import XMeans

    N = len(reduced)
    km = XMeans(max_clusters=min(max_clusters, max(1, N // 2)), seed=seed)
    if N <= CLUSTER_SAMPLE:
        return np.asarray(km.fit(reduced).labels_, dtype=np.int64), km
    sample = np.sort(np.random.default_rng(seed).choice(N, CLUSTER_SAMPLE, replace=False))
    km.fit(reduced[sample])
    return np.asarray(km.predict(reduced), dtype=np.int64), km


def train_style(entries: list[CorpusEntry], encoder=None, n_phases: int = N_PHASES, seed: int = 0,
                max_clusters: int = 64, mirror: bool = False, compute=None) -> tuple[Style, TrainReport]:
    """Learn a Style from corpus entries.

    Parameters
    ----------
    entries : list of CorpusEntry
    encoder : PoseEncoder, optional
        Default: ``PoseEncoder()`` with its documented bone table.
    n_phases : int
        Canonical phases per bar for clustering and storage.
    seed : int
        Seeds X-means.
    max_clusters : int
    mirror : bool
        Also learn the left-right mirror image of every bar (:mod:`gpchoreo.body.mirror`): dancers
        mirror moves all the time, and it doubles a small corpus's vocabulary. The mirrored bar's GP is
        the original's with its outputs mirrored (the likelihood does not change when output columns are
        swapped and negated), so nothing is fitted twice. Off by default: with the member level, it
        adds no measured variety and made joins slightly rougher (``benchmarks/variety.py``).
    compute : ComputeOptions, optional
        Where the per-motion analysis and GP fits run and whether they are cached
        (:class:`gpchoreo.learn.compute.ComputeOptions`; default: all cores, the user's cache folder).
        The style's bytes are the same for every choice.

    Returns
    -------
    style : Style
    report : TrainReport

    Raises
    ------
    ParameterError
        When no dance yields a usable bar (the report's reasons are in the message).
    """
    from .compute import training_numerics
    with training_numerics():   # the same bytes whatever the BLAS thread count (see learn.compute)
        return _train_style(entries, encoder, n_phases, seed, max_clusters, mirror, compute)


def _train_style(entries, encoder, n_phases, seed, max_clusters, mirror, compute):
    from ..body.pose import PoseEncoder

    t0 = time.perf_counter()
    encoder = encoder or PoseEncoder()
    report = TrainReport()
    from .compute import ComputeOptions
    from .motion_bars import corpus_models
    models = corpus_models(entries, encoder, n_phases, compute if compute is not None else ComputeOptions())
    owners, tempos, sources, used = _sources(entries, models, report)
    if len(owners) < 2:
        reasons = "; ".join(f"{p}: {why}" for p, why in report.left_out[:5]) or "no input"
        raise ParameterError(f"no dance with a usable beat grid ({reasons})")

    drift_cols = drift_columns(encoder)
    # Every column is detrended before the GP (motion_bars.motion_bars), horizontal positions too: a
    # dancer who travels during a bar ends it away from where it started, and a periodic fit of that
    # would jump back at the downbeat (a seam the joins then show). The horizontal trend is not
    # stored in ``drifts``, so a generated dancer keeps to their spot unless it follows ``travel``.
    trends = np.concatenate([m.change for m in used])                                 # (N, d)
    drifts = np.where(drift_cols, trends, 0.0)
    travel = np.where(drift_cols, 0.0, trends)                                        # (N, d) horizontal only
    phases = np.arange(n_phases) / n_phases
    curves = np.concatenate([m.curves for m in used])                                 # (N, P, d)
    bar_lam = np.concatenate([m.lam for m in used])
    bar_noise = np.concatenate([m.noise_var for m in used])
    bar_index = np.concatenate([m.index for m in used])
    n_bars = len(curves)
    mirrored = np.zeros(n_bars, dtype=np.int64)
    twin = np.full(n_bars, -1, dtype=np.int64)
    if mirror:
        from ..body.mirror import mirror_poses
        curves = np.concatenate([curves, mirror_poses(encoder, curves)])
        drifts = np.concatenate([drifts, mirror_poses(encoder, drifts)])
        travel = np.concatenate([travel, mirror_poses(encoder, travel)])
        bar_lam, bar_noise = np.tile(bar_lam, 2), np.tile(bar_noise, 2)
        owners, bar_index = np.tile(owners, 2), np.tile(bar_index, 2)
        mirrored = np.repeat([0, 1], n_bars)
        twin = np.concatenate([twin, np.arange(n_bars)])
    N, P, d = curves.shape
    scale = curves.reshape(-1, d).std(axis=0)
    scale = np.where(scale > 1e-6, scale, 1.0)
    scaled = curves / scale          # (N, P, d): the activity's and the clustering's features
    act = _activity(scaled)
    # A bar whose model barely moves (a held pose, a pause) is no dance move to sample.
    moving = act >= STILL_FRACTION * np.median(act)
    report.n_still += int(np.count_nonzero(~moving & (mirrored == 0)))
    # A rotation that turns far and does not come back within the bar (a pivot of the foot, a
    # spin) cannot be a periodic curve on the quaternion's components: the regression cuts
    # through the inside of the unit sphere and the renormalised rotation flips. Such bar
    # models are dropped rather than rendered as a twitch.
    g = pose_ops.quat_groups(encoder)
    qnorm = _min_quat_norm(curves, g) if len(g) else np.ones(N)
    faithful = qnorm >= MIN_QUAT_NORM
    report.n_unfaithful = int(np.count_nonzero(moving & ~faithful & (mirrored == 0)))
    ok = moving & faithful
    if mirror:   # a bar and its mirror image move alike; keep both or neither
        n0 = n_bars
        ok[:n0] &= ok[n0:]
        ok[n0:] = ok[:n0]
    keep = np.nonzero(ok)[0]
    new_index = np.full(N, -1, dtype=np.int64)
    new_index[keep] = np.arange(len(keep))
    curves, act, owners = curves[keep], act[keep], owners[keep]
    bar_index, mirrored = bar_index[keep], mirrored[keep]
    twin = np.where(twin[keep] >= 0, new_index[np.maximum(twin[keep], 0)], -1)
    bar_lam, bar_noise = bar_lam[keep], bar_noise[keep]
    drifts, travel = drifts[keep], travel[keep]
    N = len(keep)
    feats = scaled[keep].reshape(N, P * d)
    del scaled
    reduced = _pca(feats)
    labels, km = _cluster(reduced, max_clusters, seed)
    # Clusters are renumbered by size (largest first) so that `info` lists the main moves first.
    order = np.argsort(-np.bincount(labels), kind="stable")
    order = order[np.bincount(labels)[order] > 0]
    remap = np.full(labels.max() + 1, -1)
    remap[order] = np.arange(len(order))
    labels = remap[labels]
    K = len(order)

    centroids = np.zeros((K, P, d))
    medoid_member = np.zeros(K, dtype=np.int64)
    sharp_member = np.zeros(K, dtype=np.int64)
    lam = np.zeros(K)
    noise = np.zeros(K)
    centroid_drift = np.zeros((K, d))
    spread = np.zeros(K)
    for k in range(K):
        idx = np.nonzero(labels == k)[0]
        c = curves[idx].mean(axis=0)
        centroids[k] = pose_ops.renormalise(encoder, c)
        dist = np.sqrt(np.mean(((feats[idx] - (c / scale).reshape(-1)) ** 2), axis=1))
        medoid_member[k] = idx[int(np.argmin(dist))]
        # The member nearest the centroid is also the one that moves least: averaging cancels
        # motion, so the centre of a cluster is its quietest corner. The "sharp" representative
        # is the member nearest the centroid among those moving at least as much as the
        # SHARP_QUANTILE member of the cluster.
        lively = act[idx] >= np.quantile(act[idx], SHARP_QUANTILE)
        sharp_member[k] = idx[lively][int(np.argmin(dist[lively]))]
        centroid_drift[k] = drifts[idx].mean(axis=0)
        lam[k] = float(np.median(bar_lam[idx]))
        noise[k] = float(np.median(bar_noise[idx]))
        spread[k] = float(np.sqrt(np.mean(dist ** 2)))

    transitions = np.zeros((K, K))
    nxt = (owners[1:] == owners[:-1]) & (bar_index[1:] == bar_index[:-1] + 1) & (mirrored[1:] == mirrored[:-1])
    np.add.at(transitions, (labels[:-1][nxt], labels[1:][nxt]), 1.0)

    report.n_bars = N
    report.n_mirrored = int(mirrored.sum())
    report.n_clusters = K
    report.seconds = time.perf_counter() - t0
    credits = sorted({s.get("author", "") for s in sources if s.get("author")})
    style = Style(
        phases=phases, centroids=centroids, medoids=curves[medoid_member], sharps=curves[sharp_member],
        medoid_member=medoid_member, sharp_member=sharp_member, lam=lam, noise_var=noise,
        spread=spread, member_cluster=labels, member_source=owners, member_bar=bar_index,
        member_lam=bar_lam, member_noise_var=bar_noise, member_drift=drifts, centroid_drift=centroid_drift,
        transitions=transitions, feature_scale=scale,
        tempo_range=np.array([min(tempos), max(tempos)]),
        member_curves=curves, member_twin=twin, member_travel=travel,
        metadata={"mirror": bool(mirror), "encoder": encoder.get_config(), "sources": sources, "credits": credits,
                  "n_bars": N, "seed": seed, "bic_history": [float(b) for b in getattr(km, "bic_history_", [])]},
    )
    from .face_stats import face_stats_from_dances
    face = face_stats_from_dances(m.face for m in models)   # every readable dance's, as the tasks read them
    if face.n_dances:              # no face learned: the style dances with the neutral one
        style.metadata["face"] = face.to_metadata()
    return style, report
