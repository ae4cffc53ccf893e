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

    def make(scale: float) -> Motion:
        poses = render_curves(style, plan.clusters, plan.frames, plan.cluster_render, o.blend,
                              members=plan.members, gain=plan.gain, shifts=plan.shifts, scale=scale)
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
