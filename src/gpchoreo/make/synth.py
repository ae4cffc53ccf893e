"""Rendering a new dance: each bar by its cluster's GP at the bar's own frame phases, joined
over the last beat of the bar, eased in from and out to the style's neutral standing pose at the song's edges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..music.beatgrid import BeatGrid
from ..errors import ParameterError
from ..body.motion import Motion
from .sequence import choose_sequence, join_costs, transition_log_prob
from ..learn.style import Style
from .options import DanceOptions


def speed_warp(u: np.ndarray, zip_amount: float) -> np.ndarray:
    """Warp the progress ``u`` in [0, 1) through one beat: slower right after the beat, faster before.

    ``u' = (1 - z) u + z u²`` has speed ``1 - z`` just after the beat and ``1 + z`` just before the
    next one (the paper's "zippier" dances); ``z = 0`` is constant speed. Monotone for 0 <= z <= 1.
    """
    if not 0.0 <= zip_amount <= 1.0:
        raise ParameterError(f"--zip must be between 0 and 1, got {zip_amount}")
    return (1.0 - zip_amount) * u + zip_amount * u * u


def blend_weight(u: np.ndarray, shape: str = "smooth") -> np.ndarray:
    """Weight of the next move at progress ``u`` in [0, 1] through the blending beat.

    ``"linear"`` is the paper's linear interpolation; its weight starts and stops moving
    abruptly, so the joint velocity jumps by (next - current) / beat where the blend begins and
    ends. ``"smooth"`` (default) is the quintic smootherstep 6u⁵ - 15u⁴ + 10u³, whose first and
    second derivatives vanish at both ends: velocity and acceleration stay continuous at the join.
    """
    u = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    if shape == "linear":
        return u
    if shape == "smooth":
        return u * u * u * (u * (6.0 * u - 15.0) + 10.0)
    raise ParameterError(f"blend must be 'smooth' or 'linear', got {shape!r}")


@dataclass
class FramePlan:
    """Where each output frame sits in the song's bars.

    Attributes
    ----------
    bar : ndarray of int, shape (n_frames,)
        Bar index of each frame; -1 before the first bar, n_bars after the last.
    phase : ndarray, shape (n_frames,)
        Bar phase in [0, 1) (warped), continuing past the edges for lead-in/out.
    blend : ndarray, shape (n_frames,)
        Progress in [0, 1] through the blend into the *next* model (the following bar's, or the
        neutral pose at the edges); :func:`blend_weight` turns it into a weight.
    next_phase : ndarray, shape (n_frames,), optional
        Phase at which the next bar's move plays while blending in; it reaches 1 (its own downbeat
        pose) on the next downbeat. None: ``phase - 1`` (bars with the models' beat count).
    """

    bar: np.ndarray
    phase: np.ndarray
    blend: np.ndarray
    next_phase: np.ndarray | None = None


#: Beats per bar of the bar models: training cuts the corpus dances (all 4/4) into 4-beat bars.
MODEL_BEATS = 4


def plan_frames(grid: BeatGrid, times: np.ndarray, zip_amount: float = 0.0,
                blend_beats: float = 1.0, model_beats: int | None = None) -> FramePlan:
    """Bar, phase and blend progress of every output frame.

    Parameters
    ----------
    grid : BeatGrid
        The song's beats in audio seconds.
    times : ndarray, shape (n_frames,)
        Audio time of each output frame, seconds.
    zip_amount : float
        Speed warp (:func:`speed_warp`).
    blend_beats : float
        How many beats at the end of each bar blend into the next move (1 = the paper's last
        beat; at most the bar's length minus one beat, so the downbeat stays the bar's own).
    model_beats : int, optional
        Beats per bar of the bar models (the style's dances: 4). A bar with another number of
        beats (a waltz's 3) then plays the models beat by beat: its beat ``i`` is the models' beat
        ``i`` (phase ``(i + u) / model_beats``), and the next move blends in over the bar's last beat
        at the phases of the models' last beat, so that every hit of a move lands on a beat of
        the song. Without it (the paper) the bar's beats are spread evenly over the model's
        cycle, which puts a 4-beat move's hits between a waltz's beats.
    """
    bars = np.asarray(grid.bars)
    n_bars = len(bars)
    beats = np.asarray(grid.times)
    n = len(times)
    bar_of = np.full(n, -1, dtype=np.int64)
    phase = np.zeros(n)
    blend = np.zeros(n)
    next_phase = None
    for k, (s, e) in enumerate(bars):
        sel = (times >= s) & (times < e)
        if not sel.any():
            continue
        inside = beats[(beats >= s - 1e-9) & (beats < e - 1e-9)]
        knots = np.concatenate([inside, [e]]) if len(inside) and abs(inside[0] - s) < 1e-6 else np.array([s, e])
        m = len(knots) - 1
        t = times[sel]
        i = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, m - 1)
        u = (t - knots[i]) / (knots[i + 1] - knots[i])
        warped = speed_warp(u, zip_amount)
        phase[sel] = (i + warped) / m
        if model_beats is not None and m != model_beats:
            M = int(model_beats)
            if next_phase is None:
                next_phase = phase - 1.0  # frames already planned keep the plain mapping
            phase[sel] = (i + warped) / M
            # the next move plays its own last beat while it blends in, ending on its downbeat
            next_phase[sel] = np.where(i == m - 1, (M - 1 + warped) / M - 1.0, phase[sel] - 1.0)
        elif next_phase is not None:
            next_phase[sel] = phase[sel] - 1.0
        bar_of[sel] = k
        # Blend into the next move during the bar's last beat(s) (the paper's "fourth beat").
        nb = float(np.clip(blend_beats, 1e-3, max(1.0, m - 1.0)))
        pos = i + u                                   # beats since the downbeat
        into = pos >= m - nb
        blend[np.nonzero(sel)[0][into]] = (pos[into] - (m - nb)) / nb
    # Before the first bar: the neutral pose, then one beat of lead-in where the first move fades in.
    s0, e0 = bars[0]
    beat0 = (e0 - s0) / max(1, grid.meter)
    pre = times < s0
    bar_of[pre] = -1
    phase[pre] = np.mod((times[pre] - s0) / (e0 - s0), 1.0)
    blend[pre] = np.clip((times[pre] - (s0 - beat0)) / beat0, 0.0, 1.0)
    # After the last bar: the last move carries on for one beat while fading to the neutral pose.
    sl, el = bars[-1]
    beatl = (el - sl) / max(1, grid.meter)
    post = times >= el
    bar_of[post] = n_bars
    phase[post] = np.mod((times[post] - el) / (el - sl), 1.0)
    blend[post] = np.clip((times[post] - el) / beatl, 0.0, 1.0)
    if next_phase is not None:
        outside = (bar_of < 0) | (bar_of >= n_bars)
        next_phase[outside] = phase[outside] - 1.0
    return FramePlan(bar_of, phase, blend, next_phase)


def move_phase_shifts(style: Style, moves, model, fps: float = 30.0) -> dict:
    """How far to play each move ahead or behind so that its pauses land on the beats.

    A move pauses where the real bars it was learned from paused, which can be a few frames off
    their beats (a dancer hitting early or late, a bar grid read a little off from the motion).
    Each move is rendered over one bar at 120 BPM (15 frames a beat) plus a beat either side,
    posed, and its kinematic beats (speed minima after the Beat Align Score's ``fps / 12``-frame
    smoothing, :func:`gpchoreo.music.motion_beats.pauses`) compared with its beats: the shift
    within :data:`MOVE_PHASE_SEARCH` of a beat with the highest Beat Align Score wins.

    Parameters
    ----------
    style : Style
    moves : iterable of int
        The moves to measure: clusters, or members when each bar plays a member.
    model : callable
        ``model(move, phases) -> poses`` (:meth:`Style.renderer` or :meth:`Style.member_renderer`).
    fps : float

    Returns
    -------
    dict of int -> float
        Move -> bar-phase shift (cycles; +0.05 = play the move 3 frames ahead at 120 BPM).
    """
    from ..music.motion_beats import joint_speed, pauses, world_joints

    beat = 15.0
    bar = beat * MODEL_BEATS
    frames = np.arange(-beat, bar + beat)
    encoder = style.encoder()
    out = {}
    keys = sorted({int(c) for c in moves})
    speeds = {}
    # One pose decoding and forward-kinematics pass for a batch of moves (frames are independent there;
    # the speed is taken per move), far cheaper than one pass per move.
    for c0 in range(0, len(keys), MOVE_BATCH):
        batch = keys[c0:c0 + MOVE_BATCH]
        poses = np.concatenate([model(k, frames / bar) for k in batch])
        joints = world_joints(encoder.inverse_transform(poses, fps=fps)).reshape(len(batch), len(frames), -1, 3)
        for k, p in zip(batch, joints):
            speeds[k] = joint_speed(p, fps)
    for k in keys:
        x = pauses(speeds[k], smoothing=fps / 12.0) - beat   # frames from the downbeat
        if x.size == 0:
            out[k] = 0.0
            continue
        # the Beat Align Score of the move's beats shifted by each candidate (sigma 0.05 s)
        cand = np.arange(-MOVE_PHASE_SEARCH * beat, MOVE_PHASE_SEARCH * beat + 1e-9, 0.25)
        beats = beat * np.arange(MODEL_BEATS)
        d = np.abs(x[None, None, :] - (beats[None, :, None] + cand[:, None, None])).min(axis=2)
        score = np.exp(-0.5 * (d / (0.05 * fps)) ** 2).mean(axis=1)
        best = np.flatnonzero(score >= score.max() - 1e-12)
        out[k] = float(cand[best[np.argmin(np.abs(cand[best]))]] / bar)
    return out


#: A move is played at most this share of a beat ahead or behind to put its pauses on the beats.
MOVE_PHASE_SEARCH = 0.4
#: Moves posed together in one forward-kinematics pass by :func:`move_phase_shifts` (bounds its memory).
MOVE_BATCH = 64


def render_curves(style: Style, clusters: np.ndarray, plan: FramePlan, render: str = "sharp",
                  blend: str = "smooth", drift: bool = True, members: np.ndarray | None = None,
                  gain: np.ndarray | None = None, shifts: dict | None = None, scale: float = 1.0) -> np.ndarray:
    """Bar-normalised poses of every frame, shape (n_frames, d), before quaternion renormalisation.

    Frames of bar k come from cluster ``clusters[k]`` (rendered as ``render``), or, when ``members``
    (n_bars,) is given, from the style's member ``members[k]`` (one real bar's own model, its moves
    scaled by ``gain[members[k]]``, :meth:`Style.member_renderer`); in the bar's last beat they blend
    (:func:`blend_weight`) toward the next bar's cluster at the same phase (the next model reaches its own phase-0 pose
    exactly on the next downbeat, because the bar models are periodic). Outside the bars the first/
    last move blends with the style's neutral standing pose (:meth:`Style.neutral_pose`).
    ``shifts`` (move -> bar-phase shift, :func:`move_phase_shifts`; keyed by member when ``members``
    is given) plays each move that much ahead (default: none). ``scale`` multiplies every move's
    amplitude about its mean pose over the bar (:func:`gpchoreo.make.energy.scaled_model`; 1 = as is).
    """

    if members is not None:
        model, clusters = style.member_renderer(drift=drift, gain=gain), np.asarray(members)
    else:
        model = style.renderer(render, drift=drift)
    from .energy import scaled_model
    model = scaled_model(model, scale, style.phases)
    n_bars = len(clusters)
    d = style.n_dims
    out = np.zeros((len(plan.bar), d))
    from ..body import pose_ops
    encoder = style.encoder()
    rest = style.neutral_pose()

    # Phases run past the bar where a move leads into its own downbeat (phase - 1) or carries on
    # after the song's last bar (phase + 1): the periodic part wraps, the drift continues.
    shifts = shifts or {}

    def play(k, phases):
        return model(k, phases + shifts.get(int(k), 0.0))

    for b in range(-1, n_bars + 1):
        sel = np.nonzero(plan.bar == b)[0]
        if len(sel) == 0:
            continue
        ph = plan.phase[sel]
        w = blend_weight(plan.blend[sel], blend)[:, None]
        if b == -1:
            cur = np.broadcast_to(rest, (len(sel), d))
            nxt = play(clusters[0], ph - 1.0)
        elif b == n_bars:
            cur = play(clusters[-1], ph + 1.0)
            nxt = np.broadcast_to(rest, (len(sel), d))
        else:
            cur = play(clusters[b], ph)
            if b + 1 < n_bars:
                nxt = play(clusters[b + 1], ph - 1.0 if plan.next_phase is None else plan.next_phase[sel])
            else:
                nxt = cur  # the last bar's last beat: keep going, the ease-out follows
        out[sel] = pose_ops.blend(encoder, cur, nxt, w[:, 0], consistent=True)
    return out


def synthesize(style: Style, grid: BeatGrid, duration: float, options: DanceOptions | None = None,
               repeats: dict | None = None) -> tuple[Motion, np.ndarray]:
    """A new dance for a song.

    Parameters
    ----------
    style : Style
    grid : BeatGrid
        The song's beats, audio seconds.
    duration : float
        Song length, seconds; the motion covers it.
    options : DanceOptions, optional
        Seed, variety, pins, speed warp, render mode, ... (defaults: :class:`DanceOptions`).
    repeats : dict of int -> int, optional
        Bar j -> an earlier bar i whose music it repeats (bar indices from 0;
        :func:`gpchoreo.music.structure.repeated_bars`): bar j dances bar i's move family, as
        choreographies repeat a chorus, a fresh member of it or exactly bar i's as
        ``options.structure`` says (``"off"``: ignored). User pins win.

    Returns
    -------
    motion : Motion
        Dense motion of the encoder's bones at ``options.fps``, frame 0 = VMD frame 0.
    clusters : ndarray of int, shape (n_bars,)
        The cluster of every bar.

    Raises
    ------
    ParameterError
        When a pin names a bar the song does not have or a cluster the style does not have, or
        the song is shorter than one bar.
    """
    o = options if options is not None else DanceOptions()
    seed, variety, render, fps = o.seed, o.variety, o.render, o.fps
    audio_start_frame, blend = o.audio_start_frame, o.blend
    grid = fit_grid_to_song(grid, -audio_start_frame / fps, duration)
    pins = o.bar_pins()
    for b, c in pins.items():
        if not 0 <= b < grid.n_bars:
            raise ParameterError(f"--pin {b + 1}={c}: the song has {grid.n_bars} bars, numbered 1..{grid.n_bars}")
        if not 0 <= c < style.n_clusters:
            raise ParameterError(f"--pin {b + 1}={c}: the style has {style.n_clusters} clusters, "
                                 f"numbered 0..{style.n_clusters - 1}")
    # A run longer than the song is no constraint; capping it keeps the sequencer's state space
    # (cluster x run length) bounded by the song, not by the option.
    max_repeat = min(o.max_repeat, grid.n_bars)
    rng = np.random.default_rng(seed)
    from ..body import pose_ops
    by_member = render == Style.MEMBER_RENDER
    cluster_render = "sharp" if by_member else render
    if by_member:
        from .members import member_join_costs
        cost = member_join_costs(style, blend_fraction=1.0 / max(1, grid.meter), join_scale=o.join_scale)
    else:
        cost = join_costs(style.renderer(cluster_render), style.n_clusters, style.feature_scale,
                          pose_ops.quat_groups(style.encoder()), blend_fraction=1.0 / max(1, grid.meter))
    log_trans = transition_log_prob(style.transitions)
    eligible = _eligible(style, o.min_support)
    clusters = choose_sequence(grid.n_bars, cost, log_trans, rng, variety=variety, pins=pins,
                               max_repeat=max_repeat, eligible=eligible)
    copies = {j: i for j, i in (repeats or {}).items()
              if 0 <= i < j < grid.n_bars and j not in (pins or {})} if o.structure != "off" else {}
    if copies:
        # Second pass: the repeated bars copy their source's move; the sources keep theirs, and
        # the bars in between are drawn again around these pins (connectivity still holds).
        fixed = dict(pins or {})
        for j, i in sorted(copies.items()):
            fixed.setdefault(i, int(clusters[i]))
            fixed[j] = fixed[i]
        clusters = choose_sequence(grid.n_bars, cost, log_trans, rng, variety=variety, pins=fixed,
                                   max_repeat=max_repeat, eligible=eligible)
    n_frames = int(audio_start_frame + np.ceil(duration * fps)) + 1
    times = (np.arange(n_frames) - audio_start_frame) / fps
    plan = plan_frames(grid, times, o.zip, blend_beats=o.blend_beats, model_beats=MODEL_BEATS)
    members = None
    if by_member:
        from .members import choose_members
        bars = np.asarray(grid.bars)
        beats = np.asarray(grid.times)
        n_beats = np.searchsorted(beats, bars[:, 1] - 1e-6) - np.searchsorted(beats, bars[:, 0] - 1e-6)
        bar_tempo = 60.0 * np.maximum(n_beats, 1) / np.maximum(bars[:, 1] - bars[:, 0], 1e-6)
        members = choose_members(style, clusters, bar_tempo, rng, variety=variety, repeats=copies,
                                 options=o.member_options, blend_fraction=1.0 / max(1, grid.meter),
                                 repeat_mode="exact" if o.structure == "exact" else "moves",
                                 join_scale=o.join_scale)
    gain = None
    if by_member and o.amplitude > 0:
        gain = tempo_gain(style.member_tempo(), float(np.median(bar_tempo)), o.amplitude, o.max_gain)
    shifts = None
    if o.align_moves:
        # what plays in each bar: a member (its own model, scaled by its gain) or the cluster's curve
        played = members if by_member else clusters
        model = style.member_renderer(gain=gain) if by_member else style.renderer(cluster_render)
        shifts = move_phase_shifts(style, played, model, fps)
    encoder = style.encoder()

    def make(scale: float) -> Motion:
        poses = render_curves(style, clusters, plan, cluster_render, blend, members=members, gain=gain,
                              shifts=shifts, scale=scale)
        out = encoder.inverse_transform(poses, fps=fps, model_name=o.model_name)
        _keep_feet_above_floor(out)
        return out

    motion = make(1.0)
    if o.energy is not None:
        # the dance moves about as much as the style's dancers (times the user's factor), measured where
        # the bars play (the ease in and out hold the neutral pose)
        from .energy import match_energy, style_dancer_energy
        danced = np.flatnonzero((plan.bar >= 0) & (plan.bar < grid.n_bars))
        motion, _ = match_energy(make, motion, o.energy * style_dancer_energy(style, fps),
                                 int(danced[0]), int(danced[-1]) + 1)
    if o.foot_lock:
        from .footlock import lock_feet
        lock_feet(motion)
    return motion, clusters


#: Largest amplitude gain for moves slowed down to a song's tempo (its inverse: the smallest, for sped-up moves).
#: 2: a move danced at 130 BPM keeps its speed down to a 65-BPM song. At 1.5 the generated energy fell with the
#: song's tempo below ~87 BPM while real dances' energy does not (docs/variety.md, "Energy across tempi").
#: ``DanceOptions.max_gain`` defaults to this value.
MAX_GAIN = 2.0


def tempo_gain(member_tempo: np.ndarray, song_tempo: float, amplitude: float,
               max_gain: float = MAX_GAIN) -> np.ndarray:
    """How much bigger each member plays at the song's tempo: ``(member / song tempo) ** amplitude``,
    clipped to [1 / max_gain, max_gain].

    A move slowed down to a slow song loses speed and a larger move gives it back; a move sped up
    to a fast song plays smaller, so each move keeps about the speed it was danced at.

    Parameters
    ----------
    member_tempo : ndarray, shape (N,)
        BPM at which each member was danced.
    song_tempo : float
        The song's tempo, BPM.
    amplitude : float
        Exponent; 0 = every gain 1.
    max_gain : float
        Largest gain (>= 1); its inverse is the smallest.

    Returns
    -------
    ndarray, shape (N,)
    """
    ratio = np.asarray(member_tempo, dtype=np.float64) / max(song_tempo, 1e-6)
    return np.clip(np.where(ratio > 0, ratio, 1.0) ** amplitude, 1.0 / max_gain, max_gain)


def fit_grid_to_song(grid: BeatGrid, start: float, duration: float) -> BeatGrid:
    """The grid cut to the bars that the song (and the motion's frames) cover.

    A bar may run past the end of the audio by half a beat (songs often end on a downbeat
    a little after the file's last sample would allow); later bars are dropped.

    Parameters
    ----------
    grid : BeatGrid
        Audio seconds.
    start : float
        Audio time of the motion's first frame (``-audio_start_frame / fps``).
    duration : float
        Song length, seconds.

    Raises
    ------
    ParameterError
        When no full bar fits: the song is shorter than one bar.
    """
    bars = np.asarray(grid.bars).reshape(-1, 2)
    half_beat = 0.5 * grid.period if len(grid.times) > 1 else 0.0
    ok = (bars[:, 0] >= start - 1e-9) & (bars[:, 1] <= duration + half_beat)
    if not ok.any():
        raise ParameterError(f"the song ({duration:.1f} s) is shorter than one bar: no full bar in its beat grid")
    if ok.all():
        return grid
    first, last = bars[ok][0, 0], bars[ok][-1, 1]
    keep = (grid.times >= first - 1e-9) & (grid.times <= last + 1e-9)
    times, numbers = grid.times[keep], grid.beat_numbers[keep]
    if times[-1] < last - 1e-9:   # the last bar's end was extrapolated: keep it as a closing downbeat
        times = np.append(times, last)
        numbers = np.append(numbers, 1)
    return BeatGrid(times, numbers)


def _eligible(style: Style, min_support: int) -> np.ndarray:
    """Clusters with enough support; all of them when none has (a tiny style)."""
    ok = style.cluster_support() >= min_support
    return ok if ok.any() else np.ones(style.n_clusters, dtype=bool)


def _keep_feet_above_floor(motion: Motion) -> None:
    """Raise the foot IK targets wherever the heel or the toe would go below the floor.

    The ankle sits at the 足ＩＫ target and the toe follows the つま先ＩＫ target, a child of
    足ＩＫ, so a foot tilted toe-down on a target at floor height pushes the toe into the floor.
    With the standard skeleton's proportions the lowest of ankle and toe is computed from the
    target's height offset and rotation, and the offset is raised by the deficit.
    """
    from ..body.quat import rotate
    from ..body.skeleton import standard_skeleton

    sk = standard_skeleton()
    for side in ("左", "右"):
        i = motion.bone_index(f"{side}足ＩＫ")
        if i is None:
            continue
        ik = sk.index(f"{side}足ＩＫ")
        toe = sk.index(f"{side}つま先ＩＫ")
        rest_y = sk.rest_positions[ik, 1]
        toe_offset = sk.rest_positions[toe] - sk.rest_positions[ik]
        # Heights above the floor of the ankle/target (offset 0 = standing) and of the toe.
        heel = motion.positions[:, i, 1]
        toe_y = rest_y + heel + rotate(motion.quaternions[:, i], toe_offset)[:, 1]
        lift = np.maximum(0.0, -np.minimum(heel, toe_y))
        motion.positions[:, i, 1] += lift
