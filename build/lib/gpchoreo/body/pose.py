"""Pose vectors: a Motion <-> an array (n_frames, n_dims) the learning works on, and back.

The paper describes a dancer by 20 joints in 81 dimensions. gpchoreo's default bone table
keeps its spirit with MMD's dance bones:

* positions (x, y, z, MMD units, offsets from rest) of センター, 左足ＩＫ, 右足ＩＫ  -> 9 dims
* quaternions (x, y, z, w) of センター, 上半身, 上半身2, 首, 頭, 下半身, 左肩, 右肩, 左腕,
  右腕, 左ひじ, 右ひじ, 左手首, 右手首, 左足ＩＫ, 右足ＩＫ                          -> 64 dims

73 dimensions in all (:data:`DEFAULT_POSITION_BONES`, :data:`DEFAULT_BONES`). 上半身2 is
kept for every motion (at rest where a motion lacks it) so that every dance has the same
columns. Legs are driven by 足ＩＫ, so the knees and hips are not encoded: a model's leg IK
recomputes them.

Before encoding, :func:`fold_root` folds 全ての親, グルーブ and 足IK親 into センター and
足ＩＫ (where a dancer stands and how the whole body turns should live in the bones the
model learns), and quaternions are put on one hemisphere: w >= 0 in the first frame, then
continuous in time.
"""

from __future__ import annotations

import numpy as np

from . import quat as Q
from ..errors import ParameterError
from .motion import VMD_FPS, Motion

__all__ = ["PoseEncoder", "fold_root", "DEFAULT_BONES", "DEFAULT_POSITION_BONES"]

DEFAULT_POSITION_BONES = ["センター", "左足ＩＫ", "右足ＩＫ"]
DEFAULT_BONES = ["センター", "上半身", "上半身2", "首", "頭", "下半身", "左肩", "右肩", "左腕",
                 "右腕", "左ひじ", "右ひじ", "左手首", "右手首", "左足ＩＫ", "右足ＩＫ"]

#: Bones folded away by :func:`fold_root` (they end at rest).
FOLDED_BONES = ["全ての親", "グルーブ", "左足IK親", "右足IK親"]
_CENTER, _GROOVE = "センター", "グルーブ"
_LEG_IK = ["左足ＩＫ", "右足ＩＫ"]
_CONFIG_SCHEMA = 1


def _world(motion: Motion, sk, bone: int, cache: dict):
    """World (position (n,3), rotation (n,4)) of skeleton bone ``bone`` from the motion's values."""
    if bone in cache:
        return cache[bone]
    n = motion.n_frames
    j = motion.bone_index(sk.names[bone])
    t = motion.positions[:, j] if j is not None else np.zeros((n, 3))
    q = Q.normalize(motion.quaternions[:, j]) if j is not None else np.tile(Q.IDENTITY, (n, 1))
    p = int(sk.parents[bone])
    if p < 0:
        out = (sk.rest_positions[bone] + t, q)
    else:
        pp, pq = _world(motion, sk, p, cache)
        out = (pp + Q.rotate(pq, sk.rest_positions[bone] - sk.rest_positions[p] + t),
               Q.multiply(pq, q))
    cache[bone] = out
    return out


def fold_root(motion: Motion, skeleton=None) -> Motion:
    """Fold 全ての親, グルーブ and 足IK親 into センター and the 足ＩＫ bones.

    After folding those bones are at rest, and (on ``skeleton``) センター's child グルーブ
    and everything below it, and both 足ＩＫ bones, have the same world position and
    rotation as before. Rotations compose about the bones' rest positions, so the result
    depends (slightly) on the skeleton's rest offsets.

    Parameters
    ----------
    motion : Motion
    skeleton : Skeleton, optional
        Hierarchy and rest positions; :func:`~gpchoreo.body.skeleton.standard_skeleton` when
        None. It must have センター and 足ＩＫ; ancestors it lacks are ignored.

    Returns
    -------
    Motion
        A copy with the folded bones at rest; センター / 足ＩＫ are added when missing.

    Notes
    -----
    Other children of 全ての親 (rare: props, 操作中心) and other children of センター
    than グルーブ lose the folded transforms.
    """
    from .skeleton import standard_skeleton

    sk = skeleton if skeleton is not None else standard_skeleton()
    if not any(motion.has_bone(b) for b in FOLDED_BONES):
        return _with_bones(motion, [_CENTER] + _LEG_IK)
    out = _with_bones(motion, [_CENTER] + _LEG_IK)
    cache = {}
    new = {}
    if _CENTER in sk:
        c = sk.index(_CENTER)
        g = sk.get(_GROOVE)
        if g is not None and sk.parents[g] == c:
            gp, gq = _world(motion, sk, g, cache)
            # The folded センター carries the groove's world rotation and puts the groove's
            # (rest) origin where it was.
            cq = gq
            cp = gp - Q.rotate(cq, sk.rest_positions[g] - sk.rest_positions[c])
        else:
            cp, cq = _world(motion, sk, c, cache)
        new[_CENTER] = (cp - sk.rest_positions[c], cq)
    for name in _LEG_IK:
        if name in sk:
            i = sk.index(name)
            p, q = _world(motion, sk, i, cache)
            new[name] = (p - sk.rest_positions[i], q)
    for name, (t, q) in new.items():
        j = out.bone_index(name)
        out.positions[:, j] = t
        out.quaternions[:, j] = q
    for name in FOLDED_BONES:
        j = out.bone_index(name)
        if j is not None:
            out.positions[:, j] = 0.0
            out.quaternions[:, j] = Q.IDENTITY
    return out


def _with_bones(motion: Motion, names) -> Motion:
    """A copy of ``motion`` with bones ``names`` added at rest where missing."""
    extra = [n for n in names if not motion.has_bone(n)]
    m = motion.copy()
    if not extra:
        return m
    n = motion.n_frames
    rest_q = np.zeros((n, len(extra), 4))
    rest_q[..., 3] = 1.0
    return Motion(list(motion.bone_names) + extra,
                  np.concatenate([m.positions, np.zeros((n, len(extra), 3))], axis=1),
                  np.concatenate([m.quaternions, rest_q], axis=1),
                  motion.fps, motion.model_name, motion.start_frame)


class PoseEncoder:
    """Motion <-> pose vectors (n_frames, n_dims).

    Parameters
    ----------
    bones : list of str, optional
        Bones whose rotation is encoded (4 dims each, quaternion x y z w); default
        :data:`DEFAULT_BONES`.
    position_bones : list of str, optional
        Bones whose translation offset is encoded (3 dims each); default
        :data:`DEFAULT_POSITION_BONES`.
    fold : bool
        Apply :func:`fold_root` (standard skeleton) in :meth:`transform`.

    Attributes
    ----------
    columns_ : list of (str, str, str)
        (bone, 'pos' or 'quat', component 'x' 'y' 'z' or 'w') of every column: all position
        columns first, then all quaternion columns, in table order.
    n_dims_ : int
        Number of columns (73 for the defaults).
    """

    def __init__(self, bones=None, position_bones=None, fold: bool = True):
        self.bones = list(DEFAULT_BONES if bones is None else bones)
        self.position_bones = list(DEFAULT_POSITION_BONES if position_bones is None else position_bones)
        self.fold = bool(fold)
        for lst, what in ((self.bones, "bones"), (self.position_bones, "position_bones")):
            if len(set(lst)) != len(lst):
                raise ParameterError(f"PoseEncoder {what} has duplicates: {lst}")
            if not all(isinstance(b, str) and b for b in lst):
                raise ParameterError(f"PoseEncoder {what} must be non-empty bone names: {lst}")
        if not self.bones and not self.position_bones:
            raise ParameterError("PoseEncoder needs at least one bone")

    # The columns follow from the parameters alone, so there is nothing to learn.
    @property
    def columns_(self) -> list:
        cols = [(b, "pos", c) for b in self.position_bones for c in "xyz"]
        cols += [(b, "quat", c) for b in self.bones for c in "xyzw"]
        return cols

    @property
    def n_dims_(self) -> int:
        return 3 * len(self.position_bones) + 4 * len(self.bones)

    @property
    def bone_names_(self) -> list:
        """Bones of the motions :meth:`inverse_transform` returns (positions first)."""
        return list(dict.fromkeys(self.position_bones + self.bones))

    def fit(self, motions=None, y=None) -> "PoseEncoder":
        """No-op (the bone table is fixed); returns self."""
        return self

    def fold_root(self, motion: Motion) -> Motion:
        """:func:`fold_root` on the standard skeleton."""
        return fold_root(motion)

    def transform(self, motion: Motion) -> np.ndarray:
        """Encode a motion.

        Parameters
        ----------
        motion : Motion
            Bones it lacks are encoded at rest (offset 0, identity rotation).

        Returns
        -------
        poses : ndarray, shape (n_frames, n_dims_)
        """
        if self.fold:
            motion = fold_root(motion)
        n = motion.n_frames
        out = np.zeros((n, self.n_dims_))
        k = 0
        for b in self.position_bones:
            j = motion.bone_index(b)
            if j is not None:
                out[:, k:k + 3] = motion.positions[:, j]
            k += 3
        for b in self.bones:
            j = motion.bone_index(b)
            if j is None:
                out[:, k + 3] = 1.0
            else:
                q = Q.normalize(motion.quaternions[:, j])
                if n:
                    # One hemisphere: w >= 0 at the first frame, then continuous in time.
                    if q[0, 3] < 0:
                        q = -q
                    q = Q.hemisphere_continuous(q, axis=0)
                out[:, k:k + 4] = q
            k += 4
        return out

    def inverse_transform(self, poses, fps: float = VMD_FPS, model_name: str = "") -> Motion:
        """Decode pose vectors into a Motion (quaternions renormalised).

        Parameters
        ----------
        poses : array_like, shape (n_frames, n_dims_)
        fps : float
        model_name : str

        Returns
        -------
        Motion
            Bones :attr:`bone_names_`; a bone without position columns has offset 0, one
            without quaternion columns the identity.
        """
        poses = np.asarray(poses, dtype=np.float64)
        if poses.ndim != 2 or poses.shape[1] != self.n_dims_:
            raise ParameterError(f"poses must have shape (n_frames, {self.n_dims_}), got {poses.shape}")
        if not np.all(np.isfinite(poses)):
            raise ParameterError("poses contain NaN or infinite values")
        names = self.bone_names_
        m = Motion.rest(names, poses.shape[0], fps=fps, model_name=model_name)
        k = 0
        for b in self.position_bones:
            m.positions[:, m.bone_index(b)] = poses[:, k:k + 3]
            k += 3
        for b in self.bones:
            m.quaternions[:, m.bone_index(b)] = Q.normalize(poses[:, k:k + 4])
            k += 4
        return m

    # ------------------------------------------------------------------ bar normalisation

    def _horizontal_columns(self):
        """Column indices of X and Z of every position bone, and of センター's X, Z."""
        cols = []
        for i, b in enumerate(self.position_bones):
            cols.append((3 * i, 3 * i + 2))
        return cols

    def bar_normalise(self, poses):
        """Make horizontal positions relative to the bar's mean センター X/Z.

        Clusters should sort bars by how the dancer moved, not where on the stage they
        stood (DESIGN.md), so the X and Z of every position bone (センター, 足ＩＫ) are
        shifted by the same offset; Y (height) stays absolute.

        Parameters
        ----------
        poses : ndarray, shape (n_frames, n_dims_)
            The frames of one bar.

        Returns
        -------
        poses_rel : ndarray, shape (n_frames, n_dims_)
        offset : ndarray, shape (3,)
            (mean センター X, 0, mean センター Z); zeros when センター is not encoded.
        """
        poses = np.asarray(poses, dtype=np.float64)
        offset = np.zeros(3)
        if _CENTER in self.position_bones and poses.shape[0]:
            i = self.position_bones.index(_CENTER)
            offset[0] = poses[:, 3 * i].mean()
            offset[2] = poses[:, 3 * i + 2].mean()
        return self._shift(poses, -offset), offset

    def bar_denormalise(self, poses_rel, offset):
        """Undo :meth:`bar_normalise`: add ``offset`` (3,) back to the horizontal positions."""
        return self._shift(np.asarray(poses_rel, dtype=np.float64), np.asarray(offset, float))

    def _shift(self, poses, offset):
        out = poses.copy()
        for cx, cz in self._horizontal_columns():
            out[..., cx] += offset[0]
            out[..., cz] += offset[2]
        return out

    # ------------------------------------------------------------------ config

    def get_config(self) -> dict:
        """JSON-able parameters (see :meth:`from_config`)."""
        return {"schema": _CONFIG_SCHEMA, "bones": list(self.bones),
                "position_bones": list(self.position_bones), "fold": self.fold}

    @classmethod
    def from_config(cls, config: dict) -> "PoseEncoder":
        """Rebuild an encoder from :meth:`get_config` output."""
        if not isinstance(config, dict):
            raise ParameterError(f"PoseEncoder config must be a dict, got {type(config).__name__}")
        schema = config.get("schema", _CONFIG_SCHEMA)
        if schema != _CONFIG_SCHEMA:
            raise ParameterError(f"PoseEncoder config schema {schema} is not supported "
                                 f"(expected {_CONFIG_SCHEMA})")
        try:
            return cls(bones=list(config["bones"]), position_bones=list(config["position_bones"]),
                       fold=bool(config.get("fold", True)))
        except (KeyError, TypeError) as e:
            raise ParameterError(f"PoseEncoder config is missing or has a bad field: {e}") from None
