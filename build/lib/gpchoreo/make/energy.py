"""Energy normalisation: a new dance moves about as much as its style's typical dancer, whatever the song.

How much a generated dance moves (its energy: the body joints' mean speed, units/s, as
:func:`gpchoreo.measure.motion_metrics.motion_energy` defines it) depended on which moves the sequence and the
member choice picked and on the tempo gain: with the built-in corpus 8.4-9.6 units/s on one song,
about 1.2-1.35 x its real dancer's (and about the corpus's own dancers', median 8.7). Real dances'
energy shows no trend with tempo (docs/variety.md, "Energy across tempi"), so the target is one figure
per style: :func:`style_dancer_energy`, the median
over the style's dances of how fast their bars move as the style stores them, times the user's
``DanceOptions.energy``.

The dance is brought there by scaling every move's amplitude about its own mean pose over the bar
(:func:`scaled_model`) and rendering again. Per move, not per dance: the joins are blended after the
scaling, so they stay as smooth as before, and each move keeps its posture (a crouching move does not
crouch deeper, the neutral lead-in and lead-out stay as they are); a per-dance mean would also scale
the posture differences between moves and so the joins. Speed is not linear in the amplitude (the
joins, the quaternions' renormalisation and the floor do not scale), so a first scale that misses
by more than :data:`TOLERANCE` is corrected once by a secant step. The scale stays within
[:data:`MIN_SCALE`, :data:`MAX_SCALE`] so that nothing flails or freezes.

It is opt-in (``DanceOptions.energy``, ``gpchoreo dance --energy X``): on the tuning dances no fixed
target per style came closer to the real dancers than the moves as they are, because a style's typical
dancer is not the dancer of a new song (docs/variety.md, "Energy normalisation").
"""

from __future__ import annotations

import numpy as np

from ..body.motion import Motion
from ..learn.style import Style

#: Bounds of the amplitude scale: beyond 1.4 the arms of the livelier moves swing past the body;
#: below 0.7 a dance looks held back.
MIN_SCALE, MAX_SCALE = 0.7, 1.4
#: A first scale whose dance misses the target energy by more than this share is corrected once.
TOLERANCE = 0.03
#: Beats of a training bar (the style's dances are cut into 4-beat bars; :data:`gpchoreo.make.timeline.MODEL_BEATS`).
BAR_BEATS = 4


def dance_energy(motion: Motion, start: int = 0, stop: int | None = None) -> float:
    """Mean speed of the body joints (forward kinematics with leg IK on the standard skeleton) over
    frames ``start:stop``, units/s.

    The same definition as :func:`gpchoreo.measure.motion_metrics.motion_energy` on the joints that
    ``gpchoreo evaluate`` poses (central differences instead of forward ones; their means agree).

    Parameters
    ----------
    motion : Motion
    start, stop : int
        Frame range (default: all frames); at least 3 frames.
    """
    from ..music.motion_beats import joint_speed, world_joints

    part = motion.frames(start, motion.n_frames if stop is None else stop)
    return float(joint_speed(world_joints(part), motion.fps).mean())


def style_dancer_energy(style: Style, fps: float = 30.0) -> float:
    """How fast the style's typical dancer moves: the median over its dances of their bars' mean
    joint speed, units/s, each bar played by its own model at its own dance's tempo.

    Computed from what every style file stores (each member's curve, drift and its dance's tempo), so
    old style files need no new field. Mirror images are left out (they move as fast as their
    originals); a source without a tempo is left out; several sources of one dance (same
    ``dance_id``) are one dancer. The stored curves are GP posterior means with the horizontal trend
    removed, which moves about 3.5 % slower than the real bars (docs/variety.md, steps
    1-3); the median over dances keeps one long dance from standing for the whole style.

    Parameters
    ----------
    style : Style
    fps : float
        Frame rate at which the bars are played.

    Returns
    -------
    float
        Units/s; 0.0 for a style with no member of known tempo.
    """
    from ..music.motion_beats import joint_speed, world_joints

    tempo = style.member_tempo()
    own = np.flatnonzero((np.asarray(style.member_twin) < 0) & (tempo > 0))
    if own.size == 0:
        return 0.0
    sources = style.metadata.get("sources", [])
    dance = [s.get("dance_id", s.get("path", i)) for i, s in enumerate(sources)]
    model = style.member_renderer()
    lengths, poses = [], []
    for m in own:
        n = max(4, int(round(BAR_BEATS * 60.0 / tempo[m] * fps)))
        lengths.append(n)
        poses.append(model(int(m), np.arange(-1, n + 1) / n))     # one frame either side for the speed
    motion = style.encoder().inverse_transform(np.concatenate(poses), fps=fps)
    joints = world_joints(motion)
    per_dance: dict = {}
    at = 0
    for m, n in zip(own, lengths):
        speed = joint_speed(joints[at:at + n + 2], fps)[1:-1]
        at += n + 2
        src = int(style.member_source[m])
        per_dance.setdefault(dance[src] if src < len(dance) else src, []).append(speed)
    return float(np.median([np.concatenate(v).mean() for v in per_dance.values()]))


def scaled_model(model, scale: float, phases: np.ndarray):
    """``model`` with every move's amplitude scaled by ``scale`` about the move's mean pose over its bar.

    Parameters
    ----------
    model : callable
        ``model(move, phases (m,)) -> poses (m, d)`` in the encoder's bar-normalised pose space
        (:meth:`Style.renderer`, :meth:`Style.member_renderer`).
    scale : float
        1 = the move as it is.
    phases : ndarray, shape (P,)
        One bar's phases over which a move's mean pose is taken (the style's canonical phases).

    Returns
    -------
    callable
        The same signature; quaternion columns are renormalised when the poses are decoded.
    """
    if scale == 1.0:
        return model
    means: dict = {}

    def play(k, ph):
        if k not in means:
            means[k] = model(k, phases).mean(axis=0)
        mean = means[k]
        return mean + scale * (model(k, ph) - mean)

    return play


def next_scale(target: float, tried: list) -> float:
    """The amplitude scale to try next, given ``tried`` = [(scale, energy), ...] so far.

    The first step assumes energy proportional to the scale; the second is a secant step in log
    space through the last two tries (when they differ and energy rose with the scale), which
    accounts for the parts of the speed that do not scale. Clipped to [MIN_SCALE, MAX_SCALE].
    """
    s, e = tried[-1]
    ratio = target / max(e, 1e-9)
    if len(tried) >= 2:
        (s0, e0), (s1, e1) = tried[-2], tried[-1]
        if abs(np.log(s1 / s0)) > 1e-6 and e0 > 0 and e1 > 0:
            slope = np.log(e1 / e0) / np.log(s1 / s0)
            if slope > 0.2:
                return float(np.clip(s1 * ratio ** (1.0 / slope), MIN_SCALE, MAX_SCALE))
    return float(np.clip(s * ratio, MIN_SCALE, MAX_SCALE))


def match_energy(make, motion: Motion, target: float, start: int, stop: int) -> tuple[Motion, list]:
    """Render a dance again with its moves scaled until it moves at ``target`` units/s.

    Parameters
    ----------
    make : callable
        ``make(scale) -> Motion``: the dance with every move's amplitude scaled by ``scale``.
    motion : Motion
        ``make(1.0)``, already made.
    target : float
        Energy to reach, units/s (<= 0: ``motion`` is returned as is).
    start, stop : int
        The frames where the dance's bars play; the energy is measured there.

    Returns
    -------
    motion : Motion
        The dance at the last scale tried.
    tried : list of (float, float)
        (scale, energy) of every dance made, ``motion``'s last.
    """
    tried = [(1.0, dance_energy(motion, start, stop))]
    if target <= 0 or tried[0][1] <= 0:
        return motion, tried
    for _ in range(2):                       # a first scale, and once more if it missed
        if abs(tried[-1][1] / target - 1.0) <= TOLERANCE:
            break
        scale = next_scale(target, tried)
        if abs(scale - tried[-1][0]) < 1e-3:  # at a bound: nothing more to gain
            break
        motion = make(scale)
        tried.append((scale, dance_energy(motion, start, stop)))
    return motion, tried
