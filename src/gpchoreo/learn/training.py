"""Learning a Style from a corpus: grids, bars, one GP per bar, X-means over the bar models.

The steps follow Fukayama & Goto (2014): every full bar of every dance gets a GP mapping the
circular beat trajectory to poses (:mod:`gpchoreo.learn.gp`); each bar model is represented by the
poses it generates on a fixed phase grid; X-means with BIC (:mod:`gpchoreo.learn.cluster`) groups them.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field

import numpy as np

from ..body import pose_ops
from .bars import Bar, segment_bars
from ..music.beatgrid import BeatGrid
from .corpus import CorpusEntry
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


@functools.lru_cache(maxsize=8)
def _song_grid(path: str) -> BeatGrid:
    """Tracked beats of a song, cached: several motions (model fits, dancers) often share one."""
    from ..music.tracking import track_beats
    from ..io.audio import load_audio
    samples, sr = load_audio(path)
    return track_beats(samples, sr, name=path)


def grid_for_entry(entry: CorpusEntry, motion) -> tuple[BeatGrid, str]:
    """The beat grid of a training motion in motion time (seconds from VMD frame 0).

    Priority: a beats file, the song audio (tracked), a fixed bpm + offset, a bpm with the
    bar phase from the motion, and finally tempo and phase from the motion alone.
    """
    shift = entry.audio_start_frame / motion.fps
    if entry.beats is not None:
        from ..music.beatgrid import read_grid
        return read_grid(entry.beats).offset(shift), "beats file"
    if entry.audio is not None:
        return _song_grid(str(entry.audio)).offset(shift), "audio"
    if entry.bpm is not None and entry.offset is not None:
        return BeatGrid.from_bpm(entry.bpm, entry.offset, entry.meter or 4, motion.duration), "fixed bpm"
    from ..errors import NoBeatError
    from ..music.motion_beats import grid_from_motion
    if entry.bpm is not None:
        try:
            return grid_from_motion(motion, meter=entry.meter or 4, bpm=entry.bpm, name=str(entry.motion)), \
                "bpm + motion phase"
        except NoBeatError:
            meter = entry.meter or 4
            if motion.duration + 0.5 / motion.fps < meter * 60.0 / entry.bpm:
                raise
            # Too short to find a bar phase (a one-bar loop): loops and clips start on a downbeat.
            return BeatGrid.from_bpm(entry.bpm, 0.0, meter, motion.duration + 1.0 / motion.fps), \
                "bpm, starting on a downbeat"
    return grid_from_motion(motion, meter=entry.meter or 4, name=str(entry.motion)), "motion"


#: A dance whose pauses sit more than this many frames off its song's beats gets a warning.
MAX_SONG_LAG = 2


def check_song_offset(entry: CorpusEntry, motion, grid: BeatGrid) -> str | None:
    """A warning when a dance's kinematic beats disagree with its song's grid, else None.

    A real dance made for its song pauses on the song's beats; when its pauses sit more than
    :data:`MAX_SONG_LAG` frames off them, the song offset (``audio_start_frame``) is probably wrong.
    The message names the offset that would fit. The grid is used as given: a user's offset is
    never corrected silently.
    """
    from ..music.motion_beats import grid_lag
    lag, n = grid_lag(motion, grid)
    if n == 0 or abs(lag) <= MAX_SONG_LAG:
        return None
    fit = entry.audio_start_frame + lag
    if fit < 0:   # offsets start at frame 0: name the first one a whole number of beats later
        beat = motion.fps * 60.0 / grid.tempo
        fit = int(round(fit + np.ceil(-fit / beat) * beat))
    return (f"its pauses fall {abs(lag)} frames {'before' if lag < 0 else 'after'} its song's beats at "
            f"audio_start_frame = {entry.audio_start_frame}; audio_start_frame = {fit} "
            f"would fit, or a whole number of beats from it (the offset was used as given; check it)")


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
                        "tempo_bpm": round(float(grid.tempo), 3), **entry.credit,
                        "stage": dance_stage_figures(motion)})
        all_bars.extend(bars)
        owners.extend([si] * len(bars))
        tempos.append(float(grid.tempo))
        report.used.append((str(entry.motion), len(bars), float(grid.tempo), src))
        report.n_still += n_still
    return all_bars, np.asarray(owners, dtype=np.int64), tempos, sources


def dance_stage_figures(motion) -> dict:
    """How a training dance used the stage (:func:`gpchoreo.body.stage.motion_stage_measures` on the standard
    skeleton, rounded), stored with its source so a new dance can be set beside its style's dancers; empty
    for a motion too short or without the bones."""
    from ..body.stage import motion_stage_measures
    from ..errors import GpchoreoError

    try:
        figures = motion_stage_measures(motion, ik=False)   # the hips and the head hang above the leg IK
    except GpchoreoError:
        return {}
    return {k: round(float(v), 4) for k, v in figures.items()} | {"seconds": round(float(motion.duration), 2)}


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


def activity(curves: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """How much each bar model moves: mean step between neighbouring phases of its curve.

    Parameters
    ----------
    curves : ndarray, shape (N, P, d)
        Bar models on P equally spaced phases (the cycle wraps).
    scale : ndarray, shape (d,)
        Per-dimension scale, so positions and rotations count alike.

    Returns
    -------
    ndarray, shape (N,)
        Mean Euclidean distance (scaled units) between consecutive phases.
    """
    c = curves / scale
    return np.mean(np.linalg.norm(np.roll(c, -1, axis=1) - c, axis=-1), axis=1)


def _pca(X: np.ndarray, var_kept: float = 0.95, max_components: int = 48) -> np.ndarray:
    """Scores of the rows of X on the principal axes that keep ``var_kept`` of the variance.

    Computed from the eigendecomposition of the smaller Gram/covariance matrix, which gives
    the same scores as an SVD of the centred data at a fraction of the cost for wide X
    (thousands of bars x thousands of curve samples).

    Parameters
    ----------
    X : ndarray, shape (N, D)

    Returns
    -------
    ndarray, shape (N, k)
    """
    Xc = X - X.mean(axis=0)
    N, D = Xc.shape
    if N <= D:
        evals, evecs = np.linalg.eigh(Xc @ Xc.T)          # G = U S² Uᵀ, scores = U S
    else:
        evals, evecs = np.linalg.eigh(Xc.T @ Xc)          # C = V S² Vᵀ, scores = Xc V
    order = np.argsort(evals)[::-1]
    evals = np.clip(evals[order], 0.0, None)
    evecs = evecs[:, order]
    ratio = np.cumsum(evals) / max(float(np.sum(evals)), 1e-300)
    k = int(min(max_components, np.searchsorted(ratio, var_kept) + 1, len(evals)))
    if N <= D:
        return evecs[:, :k] * np.sqrt(evals[:k])
    return Xc @ evecs[:, :k]


def train_style(entries: list[CorpusEntry], encoder=None, n_phases: int = N_PHASES, seed: int = 0,
                max_clusters: int = 64, mirror: bool = False) -> tuple[Style, TrainReport]:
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

    Returns
    -------
    style : Style
    report : TrainReport

    Raises
    ------
    ParameterError
        When no dance yields a usable bar (the report's reasons are in the message).
    """
    from .cluster import XMeans
    from .gp import BarGP
    from ..body.pose import PoseEncoder

    t0 = time.perf_counter()
    encoder = encoder or PoseEncoder()
    report = TrainReport()
    bars, owners, tempos, sources = corpus_bars(entries, encoder, report)
    if len(bars) < 2:
        reasons = "; ".join(f"{p}: {why}" for p, why in report.left_out[:5]) or "no input"
        raise ParameterError(f"no dance with a usable beat grid ({reasons})")

    drift_cols = drift_columns(encoder)
    drifts = np.stack([bar_drift(b, drift_cols) for b in bars])                      # (N, d)
    # Every column is detrended before the GP, horizontal positions too: a dancer who travels
    # during a bar ends it away from where it started, and a periodic fit of that would jump back
    # at the downbeat (a seam the joins then show). The horizontal trend is not stored
    # (``drifts``), so a generated dancer keeps to their spot: the travel is spread over the bar.
    trends = np.stack([b.change for b in bars])
    travel = np.where(drift_cols, 0.0, trends)                                        # (N, d) horizontal only
    periodic = [b.poses - (b.phases - 0.5)[:, None] * tr[None, :] for b, tr in zip(bars, trends)]
    gp = BarGP().fit([b.phases for b in bars], periodic)
    phases = np.arange(n_phases) / n_phases
    curves = np.asarray(gp.predict(phases))                      # (N, P, d)
    bar_lam, bar_noise = np.asarray(gp.lam_), np.asarray(gp.noise_var_)
    bar_index = np.array([b.index for b in bars])
    mirrored = np.zeros(len(bars), dtype=np.int64)
    twin = np.full(len(bars), -1, dtype=np.int64)
    if mirror:
        from ..body.mirror import mirror_poses
        curves = np.concatenate([curves, mirror_poses(encoder, curves)])
        drifts = np.concatenate([drifts, mirror_poses(encoder, drifts)])
        travel = np.concatenate([travel, mirror_poses(encoder, travel)])
        bar_lam, bar_noise = np.tile(bar_lam, 2), np.tile(bar_noise, 2)
        owners, bar_index = np.tile(owners, 2), np.tile(bar_index, 2)
        mirrored = np.repeat([0, 1], len(bars))
        twin = np.concatenate([twin, np.arange(len(bars))])
    N, P, d = curves.shape
    scale = curves.reshape(-1, d).std(axis=0)
    scale = np.where(scale > 1e-6, scale, 1.0)
    act = activity(curves, scale)
    # A bar whose model barely moves (a held pose, a pause) is no dance move to sample.
    moving = act >= STILL_FRACTION * np.median(act)
    report.n_still += int(np.count_nonzero(~moving & (mirrored == 0)))
    # A rotation that turns far and does not come back within the bar (a pivot of the foot, a
    # spin) cannot be a periodic curve on the quaternion's components: the regression cuts
    # through the inside of the unit sphere and the renormalised rotation flips. Such bar
    # models are dropped rather than rendered as a twitch.
    g = pose_ops.quat_groups(encoder)
    qnorm = np.linalg.norm(curves[..., g], axis=-1).min(axis=(1, 2)) if len(g) else np.ones(N)
    faithful = qnorm >= MIN_QUAT_NORM
    report.n_unfaithful = int(np.count_nonzero(moving & ~faithful & (mirrored == 0)))
    ok = moving & faithful
    if mirror:   # a bar and its mirror image move alike; keep both or neither
        n0 = len(bars)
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
    feats = (curves / scale).reshape(N, P * d)
    reduced = _pca(feats)
    km = XMeans(max_clusters=min(max_clusters, max(1, N // 2)), seed=seed).fit(reduced)
    labels = np.asarray(km.labels_, dtype=np.int64)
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
    from .face_stats import learn_face_stats_from_files
    face = learn_face_stats_from_files(e.motion for e in entries)
    if face.n_dances:              # no face learned: the style dances with the neutral one
        style.metadata["face"] = face.to_metadata()
    return style, report
