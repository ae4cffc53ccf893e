"""A camera motion (カメラモーション) for a dance: shots framed on the dancer, keyed on the beats.

:func:`film` takes any dense dance (a :class:`~gpchoreo.body.motion.Motion`, a real one too) and its song's
beat grid; :func:`film_dance` takes what ``gpchoreo dance`` made. The shot plan (when to cut, which kind of
shot, which move) is ``make/camera_shots.py``; here every shot is framed and keyed:

- the dancer's bones come from forward kinematics (with leg IK) on the standard skeleton or a model's;
- the camera faces the dancer's front over the shot (her shoulders and hips), turned by the shot's yaw and
  raised by its elevation; an orbit turns it further, a push or pull changes its distance, a zoom its field of
  view, in beat-long strokes, each eased into the beat it lands on;
- the target follows the middle of the framed points, keyed on every beat (every half beat in a close-up);
- the distance is the smallest that keeps every framed point inside the 16:9 image, with the kind's margin,
  in every frame of the shot, evaluated through the keys exactly as MMD plays them
  (:func:`gpchoreo.body.camera.camera_at`): nobody leaves the frame by accident;
- a cut is two keys on adjacent frames: the last frame of one shot and the first of the next.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..body.camera import ASPECT, NEAR, camera_at, camera_axes
from ..errors import ParameterError
from ..io.vmd import CAMERA_DTYPE, LINEAR_CAMERA_INTERPOLATION, camera_vmd, make_camera_keys, write_vmd
from .camera_shots import KINDS, Shot, plan_shots

__all__ = ["Camera", "CameraOptions", "MusicCues", "film", "film_dance", "framing_points", "music_cues"]

VMD_FPS = 30.0
#: Bones the camera reads (those a skeleton lacks are skipped).
BONES = ("頭", "首", "上半身", "下半身", "左手首", "右手首", "左足首", "右足首", "左ひざ", "右ひざ", "左肩", "右肩",
         "左足", "右足")
HEAD_TOP = 3.0    # MMD units from the head bone (the base of the head) to above the hair and its ornaments
FLOOR = 1.2       # from the ankle bone down to the sole
MIN_DISTANCE = 4.0
# (x1, x2, y1, y2) bytes: target channels linear (a steady follow), rotation and distance eased into each key.
EASE = np.array([32, 95, 13, 114], dtype=np.uint8)
LINEAR = LINEAR_CAMERA_INTERPOLATION[:4]
CURVES = np.concatenate([LINEAR, LINEAR, LINEAR, EASE, EASE, LINEAR])


@dataclass(frozen=True)
class CameraOptions:
    """How a camera is made.

    Attributes
    ----------
    seed : int
        Same dance + grid + seed = the same camera, byte for byte.
    audio_start_frame : int
        The motion frame at which the song starts (the grid is in audio seconds).
    """

    seed: int = 0
    audio_start_frame: int = 0

    def __post_init__(self):
        if not 0 <= int(self.seed) < 2 ** 63:
            raise ParameterError(f"camera seed must be a whole number >= 0, got {self.seed}")
        if int(self.audio_start_frame) < 0:
            raise ParameterError(f"audio start frame must be >= 0, got {self.audio_start_frame}")


@dataclass(frozen=True)
class MusicCues:
    """What the camera hears: per-beat loudness of the transients and the repeated bars.

    Attributes
    ----------
    beat_energy : ndarray, shape (n_beats,) or None
        Mean absolute sample-to-sample change over each beat of the grid (the hi-hats and attacks).
    repeats : dict of int -> int
        Bar j -> the earlier bar whose music it repeats.
    """

    beat_energy: np.ndarray | None = None
    repeats: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Camera:
    """A camera motion.

    Attributes
    ----------
    keys : structured ndarray of CAMERA_DTYPE, shape (n_keys,)
        In frame order.
    shots : list of Shot
    """

    keys: np.ndarray
    shots: list

    def to_vmd(self, path, inputs=()) -> None:
        """Write the camera .vmd atomically (never over one of ``inputs``)."""
        write_vmd(camera_vmd(self.keys), path, inputs=inputs)


def music_cues(samples, sr: int, grid, repeats=None) -> MusicCues:
    """:class:`MusicCues` of a decoded song (``repeats`` as :func:`gpchoreo.music.structure.repeated_bars`)."""
    from ..music.density import beat_transients

    return MusicCues(beat_transients(samples, sr, grid), dict(repeats or {}))


def _rank(x) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return np.full(x.shape, 0.5)
    order = np.argsort(np.argsort(x, kind="stable"), kind="stable")
    return order / (x.size - 1)


def framing_points(world, names) -> dict:
    """Per framing name ("head", "feet" or a bone) the points to keep in frame.

    Parameters
    ----------
    world : ndarray, shape (n_frames, n_bones, 3)
        World positions of ``names``.
    names : sequence of str

    Returns
    -------
    dict of str -> ndarray, shape (n_frames, k, 3)
    """
    ix = {n: i for i, n in enumerate(names)}
    up = np.array([0.0, 1.0, 0.0])
    out = {}
    if "頭" in ix:
        h = world[:, ix["頭"]]
        out["head"] = np.stack([h + HEAD_TOP * up, h - 0.3 * up], axis=1)
    feet = [world[:, ix[n]] for n in ("左足首", "右足首") if n in ix]
    if feet:
        out["feet"] = np.stack(feet + [f - FLOOR * up for f in feet], axis=1)
    for n, i in ix.items():
        out[n] = world[:, i:i + 1]
    return out


def _facing_yaw(world, names) -> np.ndarray:
    """Per frame, the yaw (radians) a camera has when it looks at the dancer's front."""
    ix = {n: i for i, n in enumerate(names)}
    v = np.zeros((world.shape[0], 3))
    for l, r in (("左肩", "右肩"), ("左足", "右足")):
        if l in ix and r in ix:
            v += world[:, ix[l]] - world[:, ix[r]]
    # at rest the left side is +X and the dancer faces -Z; the camera in front has yaw 0
    fx, fz = v[:, 2], -v[:, 0]
    return np.arctan2(fx, -fz)


def _circular_mean(a) -> float:
    return float(np.arctan2(np.sin(a).mean(), np.cos(a).mean()))


def _smooth(x, width: int) -> np.ndarray:
    """Centred moving average of every column of ``x`` (n, d) over ``width`` frames, the ends padded with the
    end value (it counts several times). :func:`gpchoreo.body.face.smooth` averages only the frames that exist
    at the ends: one smoother for both would move the framing near every shot's cut, so each keeps its own."""
    if width <= 1 or len(x) < 2:
        return x
    k = np.ones(width) / width
    pad = np.pad(x, ((width // 2, width - 1 - width // 2), (0, 0)), mode="edge")
    return np.stack([np.convolve(pad[:, j], k, mode="valid") for j in range(x.shape[1])], axis=1)


def _key_frames(shot: Shot, beat_frames, period: float) -> np.ndarray:
    a, last = shot.start, shot.end - 1
    step = period / 2 if shot.kind == "face" else period
    inner = beat_frames[(beat_frames > a + 2) & (beat_frames < last - 2)]
    if step < period:
        inner = np.union1d(inner, np.rint(inner - step).astype(np.int64))
        inner = inner[(inner > a + 2) & (inner < last - 2)]
    return np.unique(np.concatenate([[a], inner, [last]])).astype(np.int64)


def _frame_shot(shot: Shot, frames, pts, centre, facing) -> np.ndarray:
    """The keys of one shot: framed so that ``pts`` stay inside the image in every frame."""
    kind = KINDS[shot.kind]
    a = shot.start
    p = (frames - a) / max(shot.end - 1 - a, 1)
    yaw = facing + np.radians(shot.yaw + shot.orbit * p)
    rotation = np.stack([np.full(p.shape, -np.radians(shot.elevation)), yaw, np.zeros(p.shape)], axis=1)
    factor = 1.0 + (shot.push - 1.0) * p
    fov = np.rint(shot.fov * (1.0 + (shot.zoom - 1.0) * p))   # MMD keeps whole degrees
    target = centre[frames - a]
    keys = make_camera_keys(frames, -factor, target, rotation, fov, CURVES)
    span = np.arange(a, shot.end)
    cam = camera_at(keys, span / VMD_FPS)
    local = np.einsum("nij,nmi->nmj", camera_axes(cam.rotation), pts - cam.target[:, None, :])
    tv = (np.tan(np.radians(cam.fov) / 2.0) * (1.0 - kind.margin))[:, None]
    need = np.maximum(np.abs(local[..., 0]) / (tv * ASPECT), np.abs(local[..., 1]) / tv) - local[..., 2]
    need = np.maximum(need, NEAR + 1.0 - local[..., 2]).max(axis=1)
    # camera_at's distance is linear in the keys' distances: one scale fits the whole shot
    scale = max(float(np.max(need / -cam.distance)), MIN_DISTANCE / float(np.min(factor)))
    keys["distance"] = -factor * scale * (1.0 + 1e-4)
    return keys


def film(motion, grid, options: CameraOptions | None = None, *, music: MusicCues | None = None,
         skeleton=None) -> Camera:
    """A camera for a dense dance and its song's beat grid.

    Parameters
    ----------
    motion : Motion
        The dance at 30 fps (frame 0 of the motion is VMD frame 0).
    grid : BeatGrid
        The song's beats, audio seconds; motion frame = audio time * 30 + ``options.audio_start_frame``.
    options : CameraOptions, optional
    music : MusicCues, optional
        The song's transients and repeats (:func:`music_cues`); without them the dance alone sets the pace.
    skeleton : Skeleton, optional
        The model's bones (default: gpchoreo's standard skeleton).

    Returns
    -------
    Camera
    """
    from ..body.kinematics import forward_kinematics
    from ..body.skeleton import standard_skeleton
    from ..body.stage import forward_yaw

    o = options if options is not None else CameraOptions()
    if motion.fps != VMD_FPS:
        raise ParameterError(f"the camera needs a 30 fps motion, got {motion.fps}")
    if motion.n_frames < 2:
        raise ParameterError("the motion is too short to film (fewer than 2 frames)")
    sk = skeleton if skeleton is not None else standard_skeleton()
    names = [n for n in BONES if n in sk]
    if "頭" not in names:
        raise ParameterError("the skeleton has no head bone (頭): nothing to frame")
    world_all, rot_all = forward_kinematics(motion, sk)
    world = world_all[:, [sk.index(n) for n in names]]
    n = motion.n_frames
    beat_frames = np.rint(np.asarray(grid.times) * VMD_FPS).astype(np.int64) + int(o.audio_start_frame)
    keep = (beat_frames >= 0) & (beat_frames < n)
    rng = np.random.default_rng(int(o.seed))
    numbers = np.asarray(grid.beat_numbers)[keep]
    bf = beat_frames[keep]
    bar_starts = np.flatnonzero(numbers == 1)
    period = float(np.median(np.diff(bf))) if len(bf) > 1 else 15.0
    rank = _bar_ranks(world, names, bf, bar_starts, music, keep)
    # repeats are numbered by the grid's bars; bars before frame 0 are dropped
    first_bar = int(np.sum(np.asarray(grid.beat_numbers)[:np.argmax(keep)] == 1)) if keep.any() else 0
    repeats = {j - first_bar: i - first_bar for j, i in (music.repeats if music else {}).items()
               if i >= first_bar}
    shots = plan_shots(bf, bar_starts, grid.meter, rank, n, rng, repeats)
    pts_by = framing_points(world, names)
    facing = _facing_yaw(world, names)
    # a close-up faces the face: the head turns apart from the shoulders
    head_facing = forward_yaw(rot_all[:, sk.index("頭")])
    smooth = max(3, int(round(period / 2)) | 1)
    parts = []
    for shot in shots:
        kind = KINDS[shot.kind]
        pts = np.concatenate([pts_by[b] for b in kind.bones if b in pts_by], axis=1)[shot.start:shot.end]
        mid = 0.5 * (pts.min(axis=1) + pts.max(axis=1))
        centre = _smooth(mid, smooth)
        frames = _key_frames(shot, bf, period)
        front = head_facing if shot.kind == "face" else facing
        parts.append(_frame_shot(shot, frames, pts, centre, _circular_mean(front[shot.start:shot.end])))
    keys = np.concatenate(parts) if parts else np.zeros(0, CAMERA_DTYPE)
    return Camera(keys=keys, shots=shots)


def _bar_ranks(world, names, bf, bar_starts, music, keep) -> np.ndarray:
    """Each bar's density ranked over the song: its music's transients and the dance's speed."""
    ends = [n for n in ("左手首", "右手首", "左足首", "右足首") if n in names]
    ix = [names.index(n) for n in ends] or [0]
    speed = np.linalg.norm(np.diff(world[:, ix], axis=0), axis=-1).mean(axis=1)
    acc = np.concatenate([[0.0], np.cumsum(speed)])
    edges = np.append(bf[bar_starts], bf[-1] if len(bf) else 0)
    edges = np.clip(edges, 0, len(speed))
    lengths = np.maximum(np.diff(edges), 1)
    body = np.diff(acc[edges]) / lengths
    if len(bar_starts) == 0:
        return np.zeros(0)
    score = _rank(body)
    if music is not None and music.beat_energy is not None:
        e = np.asarray(music.beat_energy)[keep]
        bars = np.split(e, bar_starts)[1:]   # the pickup before the first bar dropped
        score = 0.5 * score + 0.5 * _rank([b.mean() if b.size else 0.0 for b in bars])
    return _rank(score)


def film_dance(dance, samples=None, sr: int | None = None, options: CameraOptions | None = None,
               skeleton=None) -> Camera:
    """The camera of a :class:`~gpchoreo.make.pipeline.Dance` (its grid, motion and repeats).

    Without ``options`` the camera takes the dance's own seed and audio start frame (from its plan), so
    its beat frames are the dance's.
    """
    if options is None:
        options = CameraOptions(seed=dance.plan.options.seed, audio_start_frame=dance.plan.options.audio_start_frame)
    cues = music_cues(samples, sr, dance.grid, dance.repeats) if samples is not None else \
        MusicCues(None, dict(dance.repeats))
    return film(dance.motion, dance.grid, options, music=cues, skeleton=skeleton)
