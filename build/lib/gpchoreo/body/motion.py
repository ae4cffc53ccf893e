"""Dense motions: per-bone local positions and rotations on a regular frame grid.

A :class:`Motion` is what every later stage works on. It is made from a sparse VMD
(see :func:`gpchoreo.body.motion.sample_vmd`) and written back with
:func:`gpchoreo.io.vmd.motion_to_vmd`.

Values follow VMD semantics: ``positions`` are the bone's translation *offset from its
rest position* in its parent's frame (MMD units, 1 unit ~ 8 cm), ``quaternions`` are the
bone's local rotation as (x, y, z, w). A bone with no keys is at rest: offset 0 and the
identity quaternion (0, 0, 0, 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError

VMD_FPS = 30.0
# A lead-in longer than an hour of frames before the song starts is a typing mistake, and every frame
# costs memory: bounded so that memory follows the song's length, not an option.
MAX_AUDIO_START_FRAME = 30 * 3600


@dataclass
class Motion:
    """A dense motion of named bones.

    Parameters
    ----------
    bone_names : list of str
        Japanese MMD bone names, one per bone axis of the arrays.
    positions : ndarray, shape (n_frames, n_bones, 3), float64
        Local translation offsets from the rest pose, MMD units.
    quaternions : ndarray, shape (n_frames, n_bones, 4), float64
        Local rotations as unit quaternions (x, y, z, w).
    fps : float
        Frames per second (VMD: 30).
    model_name : str
        The model name to write into a VMD header.
    start_frame : int
        The VMD frame number of ``positions[0]`` (normally 0).
    morph_keys : ndarray of MORPH_DTYPE, optional
        The motion's face as VMD morph keys (:func:`gpchoreo.dance` makes one), written by :meth:`to_vmd`.
    """

    bone_names: list[str]
    positions: np.ndarray
    quaternions: np.ndarray
    fps: float = VMD_FPS
    model_name: str = ""
    start_frame: int = 0
    morph_keys: np.ndarray | None = field(default=None, compare=False)
    _index: dict = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        self.positions = np.asarray(self.positions, dtype=np.float64)
        self.quaternions = np.asarray(self.quaternions, dtype=np.float64)
        n_bones = len(self.bone_names)
        if self.positions.ndim != 3 or self.positions.shape[1:] != (n_bones, 3):
            raise ParameterError(
                f"positions must have shape (n_frames, {n_bones}, 3), got {self.positions.shape}")
        if self.quaternions.shape != self.positions.shape[:2] + (4,):
            raise ParameterError(
                f"quaternions must have shape {self.positions.shape[:2] + (4,)}, got {self.quaternions.shape}")
        if not self.fps > 0:
            raise ParameterError(f"fps must be positive, got {self.fps}")
        self._index = {name: i for i, name in enumerate(self.bone_names)}

    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def n_bones(self) -> int:
        return len(self.bone_names)

    @property
    def duration(self) -> float:
        """Length in seconds (``n_frames / fps``)."""
        return self.n_frames / self.fps

    @property
    def times(self) -> np.ndarray:
        """Time of each frame in seconds, shape (n_frames,), frame 0 at ``start_frame / fps``."""
        return (np.arange(self.n_frames) + self.start_frame) / self.fps

    def bone_index(self, name: str) -> int | None:
        """Index of bone ``name`` or None when the motion does not have it."""
        return self._index.get(name)

    def has_bone(self, name: str) -> bool:
        return name in self._index

    def copy(self) -> "Motion":
        return Motion(list(self.bone_names), self.positions.copy(), self.quaternions.copy(),
                      self.fps, self.model_name, self.start_frame,
                      None if self.morph_keys is None else self.morph_keys.copy())

    def to_vmd(self, path, *, keys: str = "full", model_name: str | None = None, inputs=(), morphs=None) -> None:
        """Write this motion as a .vmd that plays on any standard MMD model (leg IK on), atomically.

        Parameters
        ----------
        path : str or PathLike
            The .vmd to write (a temporary file beside it, then renamed; never one of ``inputs``).
        keys : {"full", "reduced"}
            One key per frame and bone, or far fewer keys with fitted Bezier curves, for editing in MMD.
        model_name : str, optional
            Written into the header (default: the motion's own).
        inputs : iterable of paths
            Files the caller read, which must not be overwritten.
        morphs : ndarray of MORPH_DTYPE, optional
            Morph keys to write beside the bones (a face: :func:`gpchoreo.make.face.make_face`); default the
            motion's own ``morph_keys``.
        """
        from ..io.vmd import write_vmd
        from .export import dance_to_vmd

        name = self.model_name if model_name is None else model_name
        morphs = self.morph_keys if morphs is None else morphs
        write_vmd(dance_to_vmd(self, name, keys, morphs=morphs), path, inputs=inputs)

    def frames(self, start: int, stop: int) -> "Motion":
        """The sub-motion of frames ``[start, stop)`` (indices into the arrays)."""
        return Motion(list(self.bone_names), self.positions[start:stop].copy(),
                      self.quaternions[start:stop].copy(), self.fps, self.model_name,
                      self.start_frame + start)

    @classmethod
    def rest(cls, bone_names, n_frames: int, fps: float = VMD_FPS, model_name: str = "") -> "Motion":
        """A motion of ``n_frames`` frames where every bone stays at rest."""
        n = len(bone_names)
        pos = np.zeros((n_frames, n, 3))
        quat = np.zeros((n_frames, n, 4))
        quat[..., 3] = 1.0
        return cls(list(bone_names), pos, quat, fps, model_name)


# ---------------------------------------------------------------------------------------
# Sampling sparse VMD keys into a dense Motion

#: Samples evaluated at once when sampling (bounds the temporary arrays to ~100 MB).
_CHUNK = 250_000


def sample_vmd(vmd, fps: float = VMD_FPS, bones=None, n_frames: int | None = None) -> Motion:
    """A dense motion from the sparse bone keys of a VMD, following MMD's interpolation.

    Between key k and key k+1 of a bone (sorted by frame) the motion follows the curves
    stored in key **k+1**: MMD keeps in each key the curve that *leads into* it (the curve
    edited in MMD's interpolation panel for a key shapes the approach to that key), and
    the first key's curves are unused. With progress u = (f - f_k) / (f_{k+1} - f_k) of
    the VMD frame f, each position axis uses its own curve, ``p = p_k + (p_{k+1} - p_k) y_axis(u)``,
    and the rotation is ``slerp(q_k, q_{k+1}, y_R(u))`` along the short arc. Before the
    first key a bone holds the first key, after the last it holds the last. Several keys
    of one bone at one frame: the last one in the file wins. Bones without keys are at rest.

    Parameters
    ----------
    vmd : VmdMotion
    fps : float
        Output frame rate; frame i is at VMD frame ``i * 30 / fps`` (frame 0 = VMD frame 0).
    bones : sequence of str, optional
        Bones of the output, in this order (default: the VMD's bones in order of first
        appearance). Requested bones without keys stay at rest.
    n_frames : int, optional
        Number of output frames (default: up to and including the VMD's last key).

    Returns
    -------
    Motion
        positions (n_frames, n_bones, 3), quaternions (n_frames, n_bones, 4) xyzw.
    """
    from ..io.bezier import bezier_progress, curves_from_interpolation
    from . import quat as Q

    if not fps > 0:
        raise ParameterError(f"fps must be positive, got {fps}")
    keys = vmd.bone_keys
    name_keys = vmd.bone_name_keys()
    uniq, first, inv = np.unique(name_keys, return_index=True, return_inverse=True)
    from ..io.vmd import decode_name
    uniq_names = [decode_name(u) for u in uniq]
    if bones is None:
        out_names = list(dict.fromkeys(uniq_names[i] for i in np.argsort(first)))
    else:
        out_names = list(bones)
        if len(set(out_names)) != len(out_names):
            raise ParameterError("bones must not repeat a name")
    col_of = {nm: j for j, nm in enumerate(out_names)}
    # Two raw names may decode to the same text (junk bytes): they are the same bone.
    col = np.array([col_of.get(nm, -1) for nm in uniq_names], dtype=np.int64)[inv] \
        if len(keys) else np.zeros(0, np.int64)
    if n_frames is None:
        n_frames = int(np.floor(vmd.last_frame * fps / VMD_FPS + 1e-9)) + 1
    n_frames = int(n_frames)
    if n_frames < 0:
        raise ParameterError(f"n_frames must be >= 0, got {n_frames}")
    n_b = len(out_names)
    pos = np.zeros((n_frames, n_b, 3))
    qua = np.zeros((n_frames, n_b, 4))
    qua[..., 3] = 1.0
    model = vmd.model_name
    sel = np.nonzero(col >= 0)[0]
    if sel.size == 0 or n_frames == 0:
        return Motion(out_names, pos, qua, fps, model)

    kb = col[sel]
    kf = keys["frame"][sel].astype(np.int64)
    order = np.lexsort((sel, kf, kb))       # by bone, then frame, then file order
    kb, kf, src = kb[order], kf[order], sel[order]
    keep = np.ones(len(kb), bool)
    keep[:-1] = (kb[1:] != kb[:-1]) | (kf[1:] != kf[:-1])   # the last of equal frames wins
    kb, kf, src = kb[keep], kf[keep], src[keep]
    kpos = keys["position"][src].astype(np.float64)
    kq = Q.normalize(keys["quaternion"][src].astype(np.float64))
    curves = curves_from_interpolation(keys["interpolation"][src])   # (n, 4, 4)

    # segment k -> k+1 with equal end keys (same bone): nothing moves
    static = np.zeros(len(kb), bool)
    static[:-1] = (kb[1:] == kb[:-1]) & np.all(kpos[1:] == kpos[:-1], axis=1) & np.all(kq[1:] == kq[:-1], axis=1)
    starts = np.searchsorted(kb, np.arange(n_b), "left")
    ends = np.searchsorted(kb, np.arange(n_b), "right")
    keyed = np.nonzero(ends > starts)[0]
    t = np.arange(n_frames) * (VMD_FPS / fps)   # VMD frame of each output frame

    # The key in effect at each sample (the last key at or before it, the first key before
    # it), without a search per sample: key j of a bone covers the samples from its own
    # frame up to the next key's, so repeating j that many times lays out a bone's row.
    first = np.zeros(len(kb), bool)
    first[starts[keyed]] = True
    last = np.zeros(len(kb), bool)
    last[ends[keyed] - 1] = True
    g = np.searchsorted(t, kf, "left")          # samples before each key's frame
    begin = np.where(first, 0, g)
    end = np.empty_like(g)
    end[:-1] = g[1:]
    end[last] = n_frames
    cover = np.maximum(end - begin, 0)
    # segment j -> j+1 moves only when the two keys differ
    moving = ~last & ~static

    # (n_frames, n_keyed): bone-major rows laid out by repeat, viewed time-major
    k_all = np.repeat(np.arange(len(kb), dtype=np.int32), cover).reshape(len(keyed), n_frames).T
    full = len(keyed) == n_b                    # every output bone keyed: write rows in place
    per = max(1, _CHUNK // max(len(keyed), 1))
    for a in range(0, n_frames, per):
        b = min(a + per, n_frames)
        k = k_all[a:b]
        tt = t[a:b, None]
        if full:
            # mode="clip" (k is always in range) lets take write into ``out`` without a buffer copy
            p_out = np.take(kpos, k, axis=0, out=pos[a:b], mode="clip")
            q_out = np.take(kq, k, axis=0, out=qua[a:b], mode="clip")
        else:
            p_out = kpos[k]
            q_out = kq[k]
        # only samples strictly inside a moving segment need a curve; holds, samples on
        # a key and static segments take key k as it is
        active = moving[k] & (tt > kf[k])
        if active.any():
            ka = k[active]
            na = ka + 1
            u = (np.broadcast_to(tt, k.shape)[active] - kf[ka]) / (kf[na] - kf[ka])
            cv = curves[na]                  # (n_active, 4, 4): the curve leading into key k+1
            y = bezier_progress(u[:, None], cv[..., 0], cv[..., 1], cv[..., 2], cv[..., 3])
            p0 = kpos[ka]
            p_out[active] = p0 + (kpos[na] - p0) * y[:, :3]
            q_out[active] = Q.slerp(kq[ka], kq[na], y[:, 3])
        if not full:
            pos[a:b, keyed] = p_out
            qua[a:b, keyed] = q_out
    return Motion(out_names, pos, qua, fps, model)


def load_motion(path, fps: float = VMD_FPS, bones=None) -> Motion:
    """Read a .vmd and sample it densely (frame 0 = VMD frame 0), see :func:`sample_vmd`."""
    from ..io.vmd import read_vmd
    return sample_vmd(read_vmd(path), fps=fps, bones=bones)
