"""Rendering a planned dance into frames: each bar by its move at the bar's own frame phases, joined over the
last beat of the bar, eased in from and out to the style's neutral standing pose at the song's edges.

Input is a :class:`~gpchoreo.make.plan.DancePlan`; nothing here chooses what to dance.
"""

from __future__ import annotations

import numpy as np

from ..body.motion import Motion
from ..errors import ParameterError
from ..learn.style import Style
from .timeline import FramePlan


#: ``--in-place``: the share of its steps about its spot a bar keeps at most ...
IN_PLACE_SWAY = 0.3
#: ... and how far (units) its centre may step from the spot, so the hips' span stays under 3 units.
IN_PLACE_REACH = 1.0


def in_place_sway(style: Style, plan) -> np.ndarray:
    """Per bar, the share of its steps a bar keeps on the spot: :data:`IN_PLACE_SWAY`, less for a bar whose centre
    would step further than :data:`IN_PLACE_REACH` from its spot, shape (n_bars,)."""
    from .stage import center_columns

    cc = center_columns(style.encoder())
    n = len(plan.clusters)
    if cc is None:
        return np.full(n, IN_PLACE_SWAY)
    if plan.members is not None:
        curves = np.asarray(style.member_curves)[np.asarray(plan.members)]
    else:
        curves = style.model(plan.cluster_render)[0][np.asarray(plan.clusters)]
    reach = np.abs(curves[..., list(cc)]).max(axis=(1, 2))
    gain = 1.0 if plan.gain is None or plan.members is None else np.asarray(plan.gain)[np.asarray(plan.members)]
    reach = reach * np.maximum(gain, 1.0)
    return np.minimum(IN_PLACE_SWAY, IN_PLACE_REACH / np.maximum(reach, 1e-6))


def render_plan(style: Style, plan) -> Motion:
    """The dense motion of a planned dance.

    Parameters
    ----------
    style : Style
        The style the plan was made with.
    plan : DancePlan
        From :func:`gpchoreo.make.plan.plan_dance`.

    Returns
    -------
    Motion
        Dense motion of the encoder's bones at ``plan.fps``, frame 0 = VMD frame 0; the feet above the floor,
        its energy matched (``options.energy``) and its planted feet locked (``options.foot_lock``) as the
        plan's options say.
    """
    o = plan.options
    encoder = style.encoder()
    sway = in_place_sway(style, plan) if o.in_place else None   # the same at every energy scale

    def make(scale: float) -> Motion:
        poses = render_curves(style, plan.clusters, plan.frames, plan.cluster_render, o.blend,
                              members=plan.members, gain=plan.gain, shifts=plan.shifts, scale=scale,
                              travel=plan.travel, offsets=plan.offsets, sway=sway)
        out = encoder.inverse_transform(poses, fps=o.fps, model_name=o.model_name)
        _keep_feet_above_floor(out)
        return out

    motion = make(1.0)
    if o.energy is not None:
        # the dance moves about as much as the style's dancers (times the user's factor), measured where
        # the bars play (the ease in and out hold the neutral pose)
        from .energy import match_energy, style_dancer_energy
        bar = plan.frames.bar
        danced = np.flatnonzero((bar >= 0) & (bar < plan.grid.n_bars))
        motion, _ = match_energy(make, motion, o.energy * style_dancer_energy(style, o.fps),
                                 int(danced[0]), int(danced[-1]) + 1)
    if o.foot_lock:
        from .footlock import lock_feet
        lock_feet(motion)
    return motion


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


def render_curves(style: Style, clusters: np.ndarray, plan: FramePlan, render: str = "sharp",
                  blend: str = "smooth", drift: bool = True, members: np.ndarray | None = None,
                  gain: np.ndarray | None = None, shifts: dict | None = None, scale: float = 1.0,
                  travel: np.ndarray | None = None, offsets: np.ndarray | None = None,
                  sway: np.ndarray | None = None) -> np.ndarray:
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
    ``travel`` and ``offsets`` (n_bars, d), optional: bar k also travels ``travel[k] · (φ - ½)`` around
    ``offsets[k]`` (:func:`gpchoreo.make.stage.stage_path`; the neutral pose at the edges stands where the path
    starts and ends). None: every bar on the spot. ``sway`` (n_bars,), optional, scales every horizontal position
    column of each bar (its steps about its spot; a planted foot stays planted, its steps are shorter); None = as
    danced.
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

    def play_bar(b, phases):
        """Bar b's move at ``phases`` (its own bar's phase; < 0 while it blends in), on its spot of the path."""
        poses = play(clusters[b], phases)
        if sway is not None:
            poses = np.where(horizontal, sway[b] * poses, poses)
        if travel is None:
            return poses
        return poses + (phases - 0.5)[:, None] * travel[b][None, :] + offsets[b][None, :]

    from .stage import horizontal_mask
    horizontal = horizontal_mask(encoder)[None, :]
    if travel is not None:
        rest_in = rest + offsets[0] - 0.5 * travel[0]        # the path's start: bar 0's downbeat
        rest_out = rest + offsets[-1] + 0.5 * travel[-1]     # its end: the last bar's closing downbeat
    else:
        rest_in = rest_out = rest

    for b in range(-1, n_bars + 1):
        sel = np.nonzero(plan.bar == b)[0]
        if len(sel) == 0:
            continue
        ph = plan.phase[sel]
        w = blend_weight(plan.blend[sel], blend)[:, None]
        if b == -1:
            cur = np.broadcast_to(rest_in, (len(sel), d))
            nxt = play_bar(0, ph - 1.0)
        elif b == n_bars:
            cur = play_bar(n_bars - 1, ph + 1.0)
            nxt = np.broadcast_to(rest_out, (len(sel), d))
        else:
            cur = play_bar(b, ph)
            if b + 1 < n_bars:
                nxt = play_bar(b + 1, ph - 1.0 if plan.next_phase is None else plan.next_phase[sel])
            else:
                nxt = cur  # the last bar's last beat: keep going, the ease-out follows
        out[sel] = pose_ops.blend(encoder, cur, nxt, w[:, 0], consistent=True)
    return out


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
