"""A dancer who uses the stage: every bar's own travel, strung into one path across a bounded stage.

Each training bar travels (its センター and foot IK targets end the bar elsewhere than they started; the style
stores that change as ``member_travel``). The bar models are learned on the spot, so a dance made of them stays
on one spot unless the travel is added back. Here it is, bar after bar, as a path:

- bar ``k`` plays its member's periodic part plus ``travel_k · (φ - ½)`` on every horizontal position column
  (the feet travel with their own steps, so a planted foot stays planted: no moonwalk), around the bar's mean
  position ``O_k``;
- ``O_k = O_{k-1} + (c_{k-1} + c_k) / 2`` (``c`` the センター's travel), so the centre is continuous at every
  downbeat;
- the stage bounds it: :func:`gpchoreo.make.members.choose_members` prefers, near an edge, the members of a bar's
  cluster that travel back in (:class:`StageLimits`), so the path stays on the stage without any sliding.

The stage defaults to what the style's own dancers used (each source's ``stage`` figures, written by training),
else :data:`DEFAULT_STAGE`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

#: Stage width x depth (units) when a style says nothing of its dancers' extent: about the median shared dance's
#: hips span (docs/stage.md).
DEFAULT_STAGE = (20.0, 14.0)
#: Units a bar's own steps reach about its path (the hips' span of a dance on the spot is about twice this).
SWAY = 2.0
#: The share of the stage's half-size inside which a dancer travels freely; beyond it the members travelling
#: back in are preferred, more strongly the further out.
FREE_SHARE = 0.6
_CENTER = "センター"
#: The default stage is this many times the style's dancers' median hips span.
STAGE_ROOM = 1.7


@dataclass(frozen=True)
class StageLimits:
    """Where a dancer may travel.

    Attributes
    ----------
    width, depth : float
        The stage's extent across (x) and towards/away from the camera (z), MMD units; the dancer starts in its
        middle.
    weight : float
        Cost (in median joins) of ending a bar one free half-size beyond the free zone (quadratic in the excess).
    """

    width: float
    depth: float
    weight: float = 4.0

    def __post_init__(self):
        for name in ("width", "depth"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0.0 < v <= 1000.0):
                raise ParameterError(f"--stage: the {name} must be in (0, 1000] units, got {v:g}")

    @property
    def half(self) -> np.ndarray:
        """Half the stage, (x, z), units."""
        return 0.5 * np.array([self.width, self.depth])

    def cost(self, positions: np.ndarray) -> np.ndarray:
        """Cost of a bar ending at each of ``positions`` (m, 2) (x, z) units: 0 inside the free zone, infinite
        past :meth:`inside` (the bar's steps about its path would take the hips off the stage)."""
        free = FREE_SHARE * self.half
        excess = np.maximum(np.abs(positions) - free, 0.0) / np.maximum(self.half - free, 1e-6)
        cost = self.weight * np.sum(excess ** 2, axis=-1)
        return np.where(np.all(np.abs(positions) <= self.inside, axis=-1), cost, np.inf)

    @property
    def inside(self) -> np.ndarray:
        """How far from the middle, (x, z) units, a bar may end: the half-stage less a bar's own steps about its
        path (:data:`SWAY`), at least a tenth of the half-stage."""
        return np.maximum(self.half - SWAY, 0.1 * self.half)


def parse_stage(text: str) -> tuple[float, float]:
    """``"24x16"`` -> (24.0, 16.0): ``--stage WxD`` in units."""
    parts = str(text).lower().replace("×", "x").split("x")
    try:
        w, d = (float(p) for p in parts)
    except ValueError:
        raise ParameterError(f"--stage takes WIDTHxDEPTH in units, e.g. 24x16; got {text!r}") from None
    StageLimits(w, d)   # checks the range
    return w, d


def center_columns(encoder) -> tuple[int, int] | None:
    """Columns of the センター's X and Z in the encoder's poses, or None when it does not encode them."""
    cols = list(encoder.columns_)
    try:
        return cols.index((_CENTER, "pos", "x")), cols.index((_CENTER, "pos", "z"))
    except ValueError:
        return None


def horizontal_mask(encoder) -> np.ndarray:
    """True on the X and Z columns of every position bone, shape (d,)."""
    return np.array([kind == "pos" and comp in ("x", "z") for _, kind, comp in encoder.columns_])


def style_stage(style) -> tuple[float, float]:
    """The stage for a style's dances: :data:`STAGE_ROOM` x the median of its dancers' hips spans (each source's
    ``stage`` figures), else :data:`DEFAULT_STAGE`."""
    dances = style_dance_figures(style)
    spans = np.array([[d.get("span_x", np.nan), d.get("span_z", np.nan)] for d in dances], dtype=np.float64)
    spans = spans[np.all(np.isfinite(spans) & (spans > 0), axis=1)] if spans.size else spans.reshape(0, 2)
    if not len(spans):
        return DEFAULT_STAGE
    # the free zone is FREE_SHARE of the stage and the dancer leaves it now and then: a stage of STAGE_ROOM x the
    # dancers' median span gives about their median span
    w, d = STAGE_ROOM * np.median(spans, axis=0)
    return float(np.clip(w, 2.0, 60.0)), float(np.clip(d, 2.0, 60.0))


def style_dance_figures(style) -> list[dict]:
    """The stage figures of the style's training dances (one table per source motion that has them)."""
    return [s["stage"] for s in style.metadata.get("sources", []) if isinstance(s, dict) and s.get("stage")]


def has_travel(style) -> bool:
    """True when the style's members carry any horizontal travel (a style file from before travel has none)."""
    return bool(np.any(np.asarray(style.member_travel) != 0))


def stage_path(style, members: np.ndarray, stage: StageLimits | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Every bar's travel and its mean position on the stage.

    Parameters
    ----------
    style : Style
    members : ndarray of int, shape (n_bars,)
        The member each bar plays.
    stage : StageLimits, optional
        Where a bar whose travel would end it past :attr:`StageLimits.inside` (the member choice had no member
        of the bar's cluster that kept on the stage: a small style) travels only as far as the edge: its whole
        travel, feet included, is shortened (a planted foot then slides a little; the foot lock holds it).

    Returns
    -------
    travel : ndarray, shape (n_bars, d)
        Each bar's travel (its member's), 0 outside the horizontal position columns.
    offsets : ndarray, shape (n_bars, d)
        The bar's mean センター position (x, z) on every horizontal position column, 0 elsewhere; bar 0's
        downbeat is at the stage's middle.
    """
    encoder = style.encoder()
    travel = np.asarray(style.member_travel, dtype=np.float64)[np.asarray(members, dtype=np.int64)]
    n, d = travel.shape
    offsets = np.zeros((n, d))
    cc = center_columns(encoder)
    if cc is None or n == 0:
        return travel, offsets
    c = travel[:, list(cc)]                                   # (n_bars, 2) the centre's travel
    if stage is not None:
        travel = travel * _kept_on_stage(c, stage.inside)[:, None]
        c = travel[:, list(cc)]
    start = np.concatenate([[np.zeros(2)], np.cumsum(c, axis=0)[:-1]])   # each downbeat's position
    mean = start + 0.5 * c
    mask = horizontal_mask(encoder)
    cols = list(encoder.columns_)
    for j, (bone, kind, comp) in enumerate(cols):
        if mask[j]:
            offsets[:, j] = mean[:, 0 if comp == "x" else 1]
    return travel, offsets


def _kept_on_stage(c: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """The share in [0, 1] of each bar's centre travel ``c`` (n_bars, 2) that keeps every downbeat within
    ``±bound`` (x, z) (a bar moving back in keeps all of it)."""
    keep = np.ones(len(c))
    at = np.zeros(2)
    for k, step in enumerate(c):
        end = at + step
        outward = (np.abs(end) > bound) & (np.abs(end) > np.abs(at))
        if outward.any():
            # the largest share s with |at + s step| <= max(bound, |at|) on each outward axis
            room = np.maximum(bound, np.abs(at))[outward] - np.sign(step[outward]) * at[outward]
            keep[k] = float(np.clip(np.min(room / np.abs(step[outward])), 0.0, 1.0))
        at = at + keep[k] * step
    return keep


def member_facing_and_depth(style) -> tuple[np.ndarray, np.ndarray]:
    """Each member's turned-away share and crouch depth, from its own curve.

    Returns
    -------
    turned : ndarray, shape (N,)
        Share of the member's phases with the hips (センター then 下半身) turned more than
        :data:`gpchoreo.body.stage.TURNED_DEG` from the front; 0 where the encoder lacks those bones.
    low : ndarray, shape (N,)
        The lowest センター height of the member's periodic curve, units (more negative = a deeper crouch).
    """
    from ..body import quat as Q
    from ..body.stage import TURNED_DEG, hips_yaw

    cols = list(style.encoder().columns_)
    curves = np.asarray(style.member_curves, dtype=np.float64)
    n = len(curves)
    try:
        qc = [cols.index((_CENTER, "quat", c)) for c in "xyzw"]
        ql = [cols.index(("下半身", "quat", c)) for c in "xyzw"]
        world = Q.multiply(Q.normalize(curves[..., qc]), Q.normalize(curves[..., ql]))
        yaw = hips_yaw(world.reshape(-1, 4)).reshape(curves.shape[:2])
        turned = np.mean(np.abs(yaw) > TURNED_DEG, axis=1)
    except ValueError:
        turned = np.zeros(n)
    try:
        low = curves[..., cols.index((_CENTER, "pos", "y"))].min(axis=1)
    except ValueError:
        low = np.zeros(n)
    return turned, low


@dataclass(frozen=True)
class Habits:
    """What a dance's bars should add up to, as the style's dancers do: a turned-away share and a crouch depth.

    Attributes
    ----------
    features : ndarray, shape (N, 2)
        Per member: turned-away share, lowest centre height (:func:`member_facing_and_depth`).
    target : ndarray, shape (2,)
        The style's dancers' median turned-away share (their sources' ``stage`` figures, else the members' mean)
        and the members' mean lowest centre height.
    scale : ndarray, shape (2,)
        Each feature's spread over the members (so both count alike).
    """

    features: np.ndarray
    target: np.ndarray
    scale: np.ndarray


def style_habits(style) -> Habits:
    """:class:`Habits` of a style (the member choice steers the running mean of the chosen bars toward it)."""
    turned, low = member_facing_and_depth(style)
    feats = np.stack([turned, low], axis=1)
    dances = style_dance_figures(style)
    shares = [float(d["turned_away"]) for d in dances if isinstance(d.get("turned_away"), (int, float))]
    target = np.array([float(np.median(shares)) if shares else float(turned.mean()), float(low.mean())])
    scale = np.maximum(feats.std(axis=0), 1e-6)
    return Habits(feats, target, scale)
