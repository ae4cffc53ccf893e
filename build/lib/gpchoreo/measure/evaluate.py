"""Evaluating a dance against its song: every metric of :mod:`.beat_metrics`, :mod:`.motion_metrics` and
:mod:`.variety` in one dict.

:func:`evaluate_motion` poses the motion with forward kinematics (leg IK on; the built-in
standard skeleton unless a model's is given), keeps the part that overlaps the song, and
computes on the world positions of the body joints (:data:`BODY_JOINTS`):

- Beat Align Score, Bailando and FACT variants (music beats from the grid, in motion time),
- the beat lag: the whole-frame shift of the music's beats within half a beat that maximises the
  Beat Align Score (negative = the dance hits before the music), and the score at that shift,
- smoothness at the song's bar lines (acceleration / jerk p99 at joins vs inside bars),
- foot contact (below the floor, sliding while planted, EDGE's PFC),
- motion energy, diversity of the bars' kinetic features, distinct clusters (when given),
- the Fréchet distance of the bars' kinetic features to a reference set of real bars (when given).

Time: a motion frame ``f`` plays at motion time ``f / fps``; the song's audio time ``t`` plays
at motion time ``t + audio_start_frame / fps`` (VMD convention: the song starts at frame
``audio_start_frame``).
"""

from __future__ import annotations

import numpy as np

from . import beat_metrics, motion_metrics, variety
from ..errors import GpchoreoError, NoBeatError, ParameterError
from ..io.progress import warn

#: Joints the metrics look at (in the spirit of the paper's 20 joints): the body's real joints,
#: not MMD's control bones (全ての親, IK targets, IK parents) or a model's hair and skirt bones.
BODY_JOINTS = ["センター", "下半身", "上半身", "上半身2", "首", "頭",
               "左肩", "左腕", "左ひじ", "左手首", "右肩", "右腕", "右ひじ", "右手首",
               "左足", "左ひざ", "左足首", "左つま先", "右足", "右ひざ", "右足首", "右つま先"]

FEET = (("左足首", "左つま先"), ("右足首", "右つま先"))
HIPS = ("下半身", "センター")

#: A motion and a song whose lengths differ by more than this share (or 2 s) get a warning.
LENGTH_TOLERANCE = 0.10

#: Metric name -> (short description, "higher" / "lower" / "" = which way is better, or closer to real).
METRICS = {
    "beat_align": ("Beat Align Score, Bailando (per music beat)", "higher"),
    "beat_align_fact": ("Beat Align Score, FACT (per kinematic beat)", "higher"),
    "beat_lag": ("frames the dance's hits are off the beats (< 0 = early, > 0 = late)", "closer to 0"),
    "beat_align_at_lag": ("Beat Align Score with the music shifted by beat_lag", "higher"),
    "accel_join_p99": ("joint acceleration p99 at bar joins, units/s²", "lower"),
    "accel_inside_p99": ("joint acceleration p99 inside bars, units/s²", ""),
    "accel_ratio_p99": ("join / inside acceleration p99", "lower"),
    "jerk_join_p99": ("joint jerk p99 at bar joins, units/s³", "lower"),
    "jerk_inside_p99": ("joint jerk p99 inside bars, units/s³", ""),
    "jerk_ratio_p99": ("join / inside jerk p99", "lower"),
    "foot_below_floor": ("share of frames with a foot below the floor", "lower"),
    "foot_max_penetration": ("deepest foot dip below the floor, units", "lower"),
    "foot_planted": ("share of foot samples planted", ""),
    "foot_slide_mean": ("mean horizontal speed of planted feet, units/s", "lower"),
    "foot_slide_p95": ("p95 horizontal speed of planted feet, units/s", "lower"),
    "pfc": ("Physical Foot Contact (EDGE, adapted)", "lower"),
    "energy": ("motion energy: mean joint speed, units/s", ""),
    "diversity": ("mean pairwise distance of bars' kinetic features", "higher"),
    "distinct_clusters": ("distinct clusters used", "higher"),
    "near_copy_share": ("share of bars within 0.3 units RMS of another bar (near copies)", "lower"),
    "pose_variety": ("mean RMS distance between bars' joint trajectories, units", ""),
    "kinetic_variety": ("mean distance between bars' per-joint mean speeds, units/s", ""),
    "fid_k": ("Fréchet distance of kinetic bar features to real bars", "lower"),
    "n_bars": ("bars evaluated", ""),
    "n_music_beats": ("music beats in the overlap", ""),
    "n_kinematic_beats": ("kinematic beats in the overlap", ""),
    "seconds": ("seconds evaluated (motion and song overlap)", ""),
    "stage_span_x": ("hips' span across the stage (x), units, after the first 5 s", ""),
    "stage_span_z": ("hips' span towards/away from the camera (z), units", ""),
    "stage_turned_away": ("share of frames with the hips turned > 60° from the front", ""),
    "stage_head_p5": ("head height, 5th percentile, units (lower = deeper crouches)", ""),
    "stage_path": ("length of the hips' path on the floor, units", ""),
}


def body_joint_indices(skeleton) -> list[int]:
    """Indices in ``skeleton`` of the :data:`BODY_JOINTS` it has."""
    idx = [skeleton.get(n) for n in BODY_JOINTS]
    idx = [i for i in idx if i is not None]
    if len(idx) < 2:
        raise ParameterError(f"the skeleton {skeleton.model_name!r} has fewer than 2 standard body bones "
                             f"({', '.join(BODY_JOINTS[:6])}, ...): cannot evaluate a dance on it")
    return idx


def world_positions(motion, skeleton=None):
    """Body-joint world positions of a motion, shape (n_frames, n_joints, 3), and the joint names.

    Forward kinematics with leg IK on ``skeleton`` (default: the standard skeleton).
    """
    from ..body.kinematics import forward_kinematics
    from ..body.skeleton import standard_skeleton

    sk = skeleton if skeleton is not None else standard_skeleton()
    idx = body_joint_indices(sk)
    pos, _ = forward_kinematics(motion, sk, ik=True)
    return pos[:, idx], [sk.names[i] for i in idx], sk


def _feet(names: list, skeleton):
    """Foot joint groups (indices into ``names``), their standing heights and the hip index."""
    where = {n: i for i, n in enumerate(names)}
    groups, heights = [], []
    for foot in FEET:
        g = [where[n] for n in foot if n in where]
        if not g:
            return None, None, None
        groups.append(g)
        heights.extend(float(skeleton.rest_positions[skeleton.index(names[i]), 1]) for i in g)
    hip = next((where[h] for h in HIPS if h in where), None)
    return groups, heights, hip


def bar_features(positions, fps: float, bars) -> np.ndarray:
    """Kinetic features of the bars that lie wholly inside the positions' span, shape (n, D).

    ``bars`` (n_bars, 2) are seconds in the positions' time (frame 0 = 0 s).
    """
    bars = np.asarray(bars, dtype=np.float64).reshape(-1, 2)
    end = positions.shape[0] / fps
    keep = (bars[:, 0] >= -1e-9) & (bars[:, 1] <= end + 1e-9)
    if not keep.any():
        return np.zeros((0, 3 * positions.shape[1] + 2))
    return variety.kinetic_bar_features(positions, fps, bars[keep])


def motion_bar_features(motion, grid, audio_start_frame: int = 0, skeleton=None) -> np.ndarray:
    """Kinetic features of a motion's full bars (reference sets for :func:`evaluate_motion`).

    ``grid`` is in audio time, shifted by ``audio_start_frame / fps`` like in :func:`evaluate_motion`.
    """
    pos, _, _ = world_positions(motion, skeleton)
    bars = np.asarray(grid.bars) + audio_start_frame / motion.fps
    return bar_features(pos, motion.fps, bars)


def _overlap(motion_frames: int, fps: float, grid, audio_start_frame: int, duration):
    """First and last+1 frame of the motion that the song covers, warning when lengths differ a lot."""
    shift = audio_start_frame / fps
    if duration is None:
        bars = np.asarray(grid.bars)
        duration = float(max(grid.times[-1], bars[-1, 1] if len(bars) else 0.0))
    if not (np.isfinite(duration) and duration > 0):
        raise ParameterError(f"song duration must be positive, got {duration}")
    motion_len = motion_frames / fps
    song_end = shift + duration
    after_start = motion_len - max(shift, 0.0)
    diff = abs(after_start - duration)
    if diff > max(2.0, LENGTH_TOLERANCE * duration):
        warn(f"the motion runs {after_start:.1f} s from the song's start, the song {duration:.1f} s: "
             f"evaluating the {max(0.0, min(motion_len, song_end) - max(0.0, shift)):.1f} s they overlap")
    f0 = int(np.ceil(max(0.0, shift) * fps - 1e-9))
    f1 = int(min(motion_frames, np.floor(song_end * fps + 1e-9) + 1))
    if f1 - f0 < 5:
        raise ParameterError(f"the motion ({motion_len:.1f} s) and the song (motion time {shift:.1f} .. "
                             f"{song_end:.1f} s) overlap by fewer than 5 frames")
    return f0, f1


def evaluate_motion(motion, grid, audio_start_frame: int = 0, skeleton=None, duration: float | None = None,
                    clusters=None, reference_features=None, positions=None) -> dict:
    """All dance metrics of a motion against its song's beat grid.

    Parameters
    ----------
    motion : Motion
        The dance (30 fps dense motion, frame 0 = VMD frame 0).
    grid : BeatGrid
        The song's beats in audio seconds.
    audio_start_frame : int
        The motion frame at which the song starts.
    skeleton : Skeleton, optional
        A model's bones (:func:`gpchoreo.io.model.read_model`); default the standard skeleton.
    duration : float, optional
        Song length in seconds; default the end of the grid's last bar (or its last beat).
    clusters : array_like of int, optional
        The cluster of each generated bar (for ``distinct_clusters``).
    reference_features : ndarray, shape (m, D), optional
        Kinetic bar features of real dances (:func:`motion_bar_features`) for ``fid_k``.
    positions : ndarray, shape (n_frames, n_joints, 3), optional
        Precomputed body-joint world positions (skips FK); must match :data:`BODY_JOINTS` on
        ``skeleton``.

    Returns
    -------
    dict
        The keys of :data:`METRICS` (``distinct_clusters`` and ``fid_k`` only when their inputs
        are given), all finite floats / ints.

    Raises
    ------
    ParameterError
        When no bone moves, the motion and the song do not overlap, or fewer than 2 bars overlap.
    NoBeatError
        When no music beat falls in the overlap.
    """
    fps = float(motion.fps)
    if positions is None:
        positions, names, sk = world_positions(motion, skeleton)
    else:
        from ..body.skeleton import standard_skeleton
        sk = skeleton if skeleton is not None else standard_skeleton()
        names = [sk.names[i] for i in body_joint_indices(sk)]
    f0, f1 = _overlap(positions.shape[0], fps, grid, audio_start_frame, duration)
    pos = positions[f0:f1]
    speed = motion_metrics.mean_joint_speed(pos, fps)
    if speed.max() < motion_metrics.STILL_SPEED:
        raise ParameterError(f"the motion{' ' + repr(motion.model_name) if motion.model_name else ''} has no "
                             "moving bones where it overlaps the song: nothing to evaluate")
    # audio time -> time in the cropped positions (frame f0 = 0 s)
    shift = audio_start_frame / fps - f0 / fps
    span = pos.shape[0] / fps
    music = np.asarray(grid.times) + shift
    music = music[(music >= 0) & (music <= span)]
    if music.size == 0:
        raise NoBeatError(f"no beat of the song falls inside the {span:.1f} s where motion and song overlap")
    kin = beat_metrics.kinematic_beats(pos, fps)
    out: dict = {}
    out["beat_align"] = beat_metrics.beat_align_score(music, kin)
    # FACT's variant averages over kinematic beats; a motion that never pauses has none and hits none.
    out["beat_align_fact"] = beat_metrics.beat_align_score_fact(music, kin) if kin.size else 0.0
    out["beat_lag"], out["beat_align_at_lag"] = beat_metrics.beat_lag(music, kin, fps, period=_beat_period(grid))

    bars = np.asarray(grid.bars) + shift
    inside = bars[(bars[:, 0] >= -1e-9) & (bars[:, 1] <= span + 1e-9)] if len(bars) else bars
    if len(inside) < 2:
        raise ParameterError(f"only {len(inside)} full bar(s) of the song fall inside the {span:.1f} s "
                             "where motion and song overlap; need at least 2")
    # joins: every bar line between two consecutive bars of the overlap
    joins = inside[1:, 0]
    sm = motion_metrics.join_smoothness(pos, fps, joins)
    for name in ("accel", "jerk"):
        out[f"{name}_join_p99"] = sm[f"{name}_boundary_p99"]
        out[f"{name}_inside_p99"] = sm[f"{name}_inside_p99"]
        out[f"{name}_ratio_p99"] = sm[f"{name}_ratio_p99"]

    groups, heights, hip = _feet(names, sk)
    if groups is not None:
        fc = motion_metrics.foot_contact(pos, fps, groups, foot_heights=heights, hip_index=hip)
        out["foot_below_floor"] = fc["below_floor_share"]
        out["foot_max_penetration"] = fc["max_penetration"]
        out["foot_planted"] = fc["planted_share"]
        out["foot_slide_mean"] = fc["slide_speed_mean"]
        out["foot_slide_p95"] = fc["slide_speed_p95"]
        if "pfc" in fc:
            out["pfc"] = fc["pfc"]

    out["energy"] = motion_metrics.motion_energy(pos, fps)
    feats = variety.kinetic_bar_features(pos, fps, inside)
    out["diversity"] = variety.diversity(feats)
    out.update(variety_metrics(pos, fps, inside, names))
    if clusters is not None:
        out["distinct_clusters"] = variety.distinct_count(clusters)
    if reference_features is not None:
        ref = np.asarray(reference_features, dtype=np.float64)
        if ref.ndim != 2 or ref.shape[1] != feats.shape[1]:
            raise ParameterError(f"reference features must have shape (m, {feats.shape[1]}), got {ref.shape}")
        out["fid_k"] = variety.frechet_distance(feats, ref, standardize=True)
    out["n_bars"] = int(len(inside))
    out["n_music_beats"] = int(music.size)
    out["n_kinematic_beats"] = int(kin.size)
    out["seconds"] = float(span)
    from ..body.stage import motion_stage_measures
    out.update({f"stage_{k}": v for k, v in motion_stage_measures(motion, sk).items()})
    for k, v in out.items():
        if not np.isfinite(v):
            raise GpchoreoError(f"metric {k} is not finite ({v}): the motion or the grid is degenerate")
    return out


def variety_metrics(positions, fps: float, bars, names) -> dict:
    """Near-copy share, pose variety and kinetic variety of a dance's bars (:mod:`.variety`).

    ``positions`` (n_frames, n_joints, 3) body joints named ``names``; ``bars`` (n_bars, 2) seconds
    in the positions' time. Horizontal positions are taken relative to the bar's mean hip position.
    """
    hip = next((names.index(h) for h in HIPS if h in names), None)
    traj = variety.bar_trajectories(positions, fps, bars, hip_index=hip)
    return {"near_copy_share": variety.near_copy_share(traj), "pose_variety": variety.pose_variety(traj),
            "kinetic_variety": variety.kinetic_variety(positions, fps, bars)}


def _beat_period(grid) -> float | None:
    """The grid's median beat period in seconds (None with fewer than two beats)."""
    t = np.asarray(grid.times, dtype=np.float64)
    return float(np.median(np.diff(t))) if t.size >= 2 else None


def format_table(results: dict) -> str:
    """A plain-text table: one row per metric, one column per system (``results``: name -> dict)."""
    names = list(results)
    keys = [k for k in METRICS if any(k in r for r in results.values())]
    width = max(len(k) for k in keys)
    head = f"{'metric':<{width}}  " + "  ".join(f"{n:>12}" for n in names)
    lines = [head, "-" * len(head)]
    for k in keys:
        cells = []
        for n in names:
            v = results[n].get(k)
            cells.append(f"{'-':>12}" if v is None else f"{_fmt(v):>12}")
        lines.append(f"{k:<{width}}  " + "  ".join(cells))
    return "\n".join(lines)


def _fmt(v) -> str:
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    a = abs(v)
    if a >= 1000:
        return f"{v:.0f}"
    if a >= 10:
        return f"{v:.1f}"
    if a >= 0.01 or a == 0:
        return f"{v:.3f}"
    return f"{v:.2e}"
