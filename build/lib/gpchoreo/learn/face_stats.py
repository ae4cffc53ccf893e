"""What a style does with its face, learned from the training dances' own morph keys, stored in the style file.

From every training .vmd that has a face (at least :data:`MIN_FACE_KEYS` morph keys): how often the dancer
blinks and how irregularly (:mod:`gpchoreo.measure.face_metrics` definitions), how many blinks are winks, how the
lip sync shares its five vowels, and which expressions (笑い, 真面目, ...) it holds for how much of the dance, at
what weight, and whether in its lively or its calm parts (the correlation of the expression being on with the
body's speed: the dance moves most in the chorus). The numbers go into the style's JSON metadata under
``"face"``; a style without them (trained on faceless dances, or made before schema 3) gets :data:`NEUTRAL`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

__all__ = ["FaceStats", "NEUTRAL", "EXPRESSIONS", "learn_face_stats", "learn_face_stats_from_files", "face_stats_of",
           "check_face_metadata", "dance_face", "face_stats_from_dances"]

#: Expression morphs of the standard MMD model set: eyes and brows (the mouth, にやり included, is the lip sync's).
EXPRESSIONS = ("笑い", "にこり", "真面目", "困る", "怒り", "びっくり", "なごみ", "はぅ", "じと目", "上", "下")
#: A dance with fewer morph keys has no face to learn from (a model's reset keys at frame 0 only).
MIN_FACE_KEYS = 20
#: An expression is on where its weight exceeds this.
ON_WEIGHT = 0.3
#: Expressions kept: the most used ones, each on for at least MIN_SHARE of the dances' frames.
MAX_EXPRESSIONS = 3
MIN_SHARE = 0.02


@dataclass(frozen=True)
class FaceStats:
    """A style's face.

    Attributes
    ----------
    blinks_per_min, blink_cv : float
        Blink rate a minute and the coefficient of variation of the intervals between blinks.
    wink_share : float
        Share of the blinks that are winks (ウィンク), 0..1.
    vowel_shares : tuple of 5 floats
        Share of あ い う え お in the lip sync's summed weight (sums to 1).
    expressions : tuple of dict
        Each ``{"name": str, "share": float, "weight": float, "energy_corr": float}``: the morph, the share of
        frames it is on, its median weight when on, and the correlation of its being on with the body's speed.
    n_dances : int
        Training dances the numbers come from (0: the neutral default).
    """

    blinks_per_min: float = 24.0
    blink_cv: float = 0.6
    wink_share: float = 0.0
    vowel_shares: tuple = (0.28, 0.22, 0.18, 0.12, 0.20)
    expressions: tuple = field(default_factory=tuple)
    n_dances: int = 0

    def to_metadata(self) -> dict:
        d = asdict(self)
        d["vowel_shares"] = [float(v) for v in self.vowel_shares]
        d["expressions"] = [dict(e) for e in self.expressions]
        return d

    @classmethod
    def from_metadata(cls, d: dict) -> "FaceStats":
        return cls(blinks_per_min=float(d["blinks_per_min"]), blink_cv=float(d["blink_cv"]),
                   wink_share=float(d["wink_share"]), vowel_shares=tuple(float(v) for v in d["vowel_shares"]),
                   expressions=tuple(dict(e) for e in d["expressions"]), n_dances=int(d["n_dances"]))


#: The face of a style that learned none: blinks at an average dancer's rate, no expression, a spread of vowels
#: (Japanese lyrics' rough vowel frequencies).
NEUTRAL = FaceStats()


def face_stats_of(style) -> FaceStats:
    """The style's face statistics, or :data:`NEUTRAL` for a style without any."""
    d = (getattr(style, "metadata", None) or {}).get("face")
    return FaceStats.from_metadata(d) if d else NEUTRAL


_SPEED_BONES = ("センター", "上半身", "下半身", "左腕", "右腕", "左ひじ", "右ひじ", "頭")


def _body_speed(vmd, n_frames: int, motion=None) -> np.ndarray:
    """How fast the body moves at every frame (sum of the main bones' rotation change per frame), shape (n_frames,).

    ``motion``: the dance already sampled at 30 fps from ``vmd`` (a training task's), read instead of sampling
    it again (a tenth of the task): a bone it lacks has no keys (at rest), and after its last frame every
    bone holds its last key, as a sampling to ``n_frames`` would give. Its rotations can differ from a
    sampling of these bones alone in the last bits of the interpolation curves' solve, far below the
    rounding of the statistics stored (:func:`face_stats_from_dances`).
    """
    from ..body.motion import sample_vmd

    if motion is None or motion.n_frames == 0:
        q = sample_vmd(vmd, bones=list(_SPEED_BONES), n_frames=n_frames).quaternions
    else:
        cols = [motion.bone_index(b) for b in _SPEED_BONES]
        q = np.zeros((motion.n_frames, len(cols), 4))
        q[..., 3] = 1.0
        for j, c in enumerate(cols):
            if c is not None:
                q[:, j] = motion.quaternions[:, c]
        q = q[:n_frames] if len(q) >= n_frames else np.concatenate([q, np.repeat(q[-1:], n_frames - len(q), 0)])
    dot = np.abs(np.sum(q[1:] * q[:-1], axis=-1)).clip(0.0, 1.0)
    speed = np.r_[0.0, (1.0 - dot).sum(axis=1)]
    return speed


def dance_face(vmd, motion=None) -> dict | None:
    """The face numbers of one dance (plain data: JSON once ``vowels`` is a list), or None when it has no face.

    ``motion``: its bones already sampled at 30 fps (see :func:`_body_speed`).
    """
    from ..body import face
    from ..io.morphs import morph_key_names, sample_morphs

    if len(vmd.morph_keys) < MIN_FACE_KEYS:
        return None
    n = vmd.n_frames
    onsets = face.blink_onsets(vmd, n)
    rate, cv = face.blink_stats(onsets, n)
    names = set(morph_key_names(vmd.morph_keys))
    winks = face.blink_onsets(vmd, n, face.WINK_MORPHS)
    vowels = sample_morphs(vmd, face.VOWELS, n).sum(axis=0)
    used = [e for e in EXPRESSIONS if e in names]
    expr = {}
    if used:
        w = sample_morphs(vmd, used, n)
        speed = face.smooth(_body_speed(vmd, n, motion), 60)
        for j, name in enumerate(used):
            on = w[:, j] > ON_WEIGHT
            if not on.any():
                continue
            corr = float(np.corrcoef(on.astype(float), speed)[0, 1]) if on.std() > 0 and speed.std() > 0 else 0.0
            expr[name] = (float(on.mean()), float(np.median(w[on, j])), corr)
    return {"rate": rate, "cv": cv, "n_blinks": len(onsets), "winks": len(winks), "vowels": vowels, "expr": expr}


def learn_face_stats(vmds) -> FaceStats:
    """A style's face from its training dances.

    Parameters
    ----------
    vmds : iterable of VmdMotion
        The training dances as read (their morph keys and bone keys).

    Returns
    -------
    FaceStats
        :data:`NEUTRAL` when no dance has a face.
    """
    return face_stats_from_dances(dance_face(v) for v in vmds)


def face_stats_from_dances(faces) -> FaceStats:
    """A style's face from its dances' :func:`dance_face` numbers (None for a dance without a face).

    Training computes each dance's numbers where it reads the dance (a worker process, or the cache) and
    combines them here, in corpus order.
    """
    faces = [f for f in faces if f is not None]
    if not faces:
        return NEUTRAL
    blinking = [f for f in faces if f["n_blinks"] >= 5 and np.isfinite(f["cv"])]
    rate = float(np.median([f["rate"] for f in blinking])) if blinking else NEUTRAL.blinks_per_min
    cv = float(np.median([f["cv"] for f in blinking])) if blinking else NEUTRAL.blink_cv
    n_blinks = sum(f["n_blinks"] for f in faces)
    wink_share = float(sum(f["winks"] for f in faces) / n_blinks) if n_blinks else 0.0
    vowels = np.sum([f["vowels"] for f in faces], axis=0)
    shares = tuple(float(v) for v in vowels / vowels.sum()) if vowels.sum() > 0 else NEUTRAL.vowel_shares
    pooled: dict = {}
    for f in faces:
        for name, (share, weight, corr) in f["expr"].items():
            pooled.setdefault(name, []).append((share, weight, corr))
    expressions = []
    for name, rows in pooled.items():
        share = float(sum(r[0] for r in rows) / len(faces))     # a dance without it counts as 0
        if share >= MIN_SHARE:
            expressions.append({"name": name, "share": round(share, 4),
                                "weight": round(float(np.median([r[1] for r in rows])), 3),
                                "energy_corr": round(float(np.mean([r[2] for r in rows])), 3)})
    expressions.sort(key=lambda e: -e["share"])
    return FaceStats(blinks_per_min=round(rate, 3), blink_cv=round(cv, 3), wink_share=round(wink_share, 4),
                     vowel_shares=tuple(round(s, 4) for s in shares),
                     expressions=tuple(expressions[:MAX_EXPRESSIONS]), n_dances=len(faces))


def learn_face_stats_from_files(paths) -> FaceStats:
    """:func:`learn_face_stats` of .vmd files; a file that cannot be read is skipped (training reports it)."""
    from ..errors import GpchoreoError
    from ..io.vmd import read_vmd

    def read_all():
        for p in paths:
            try:
                yield read_vmd(p)
            except GpchoreoError:
                continue

    return learn_face_stats(read_all())


def check_face_metadata(d, path) -> None:
    """InvalidFileError naming ``path`` unless ``d`` (the metadata's ``"face"``) is a well-formed face."""
    import math

    from ..errors import InvalidFileError

    def bad(what):
        raise InvalidFileError(path, f"metadata field 'face': {what}", "metadata")

    def number(x, lo, hi):
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and lo <= x <= hi

    if not isinstance(d, dict):
        bad("must be a table")
    for key, lo, hi in (("blinks_per_min", 0.0, 120.0), ("blink_cv", 0.0, 10.0), ("wink_share", 0.0, 1.0)):
        if not number(d.get(key), lo, hi):
            bad(f"'{key}' must be a number in {lo:g}..{hi:g}")
    shares = d.get("vowel_shares")
    if not (isinstance(shares, list) and len(shares) == 5 and all(number(s, 0.0, 1.0) for s in shares)
            and sum(shares) > 0):
        bad("'vowel_shares' must be five numbers in 0..1")
    if not (isinstance(d.get("n_dances"), int) and not isinstance(d.get("n_dances"), bool) and d["n_dances"] >= 0):
        bad("'n_dances' must be a whole number >= 0")
    exprs = d.get("expressions")
    if not (isinstance(exprs, list) and len(exprs) <= 16):
        bad("'expressions' must be a list (at most 16)")
    for e in exprs:
        if not (isinstance(e, dict) and isinstance(e.get("name"), str) and 0 < len(e["name"].encode("cp932", "replace")) <= 15
                and number(e.get("share"), 0.0, 1.0) and number(e.get("weight"), 0.0, 1.0)
                and number(e.get("energy_corr"), -1.0, 1.0)):
            bad("every expression needs a name (at most 15 bytes), share and weight in 0..1, energy_corr in -1..1")
