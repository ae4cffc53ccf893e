"""Bone hierarchies of MMD models: the :class:`Skeleton`, read from a model file or built in.

A :class:`Skeleton` holds what gpchoreo needs of a model: bone names, parents, world rest
positions, flags, IK chains, deform layers and append (付与) rotation. It comes from
:func:`load_skeleton` (a .pmx/.pmd file, read by :mod:`gpchoreo.io.model`) or :func:`standard_skeleton`
(a built-in typical model). :func:`gpchoreo.body.kinematics.forward_kinematics` poses it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidFileError, ParameterError
from ..io.model import read_model, read_model_bytes
from ..io.model_records import (FLAG_APPEND_LOCAL, FLAG_APPEND_ROTATE,  # noqa: F401 (re-exported)
                                FLAG_APPEND_TRANSLATE, FLAG_EXTERNAL_PARENT, FLAG_FIXED_AXIS, FLAG_IK,
                                FLAG_LOCAL_AXIS, FLAG_MOVABLE, FLAG_OPERABLE, FLAG_PHYSICS_AFTER, FLAG_ROTATABLE,
                                FLAG_TAIL_BONE, FLAG_VISIBLE, IKChain, IKLink, ModelBones)

__all__ = ["Skeleton", "IKChain", "IKLink", "standard_skeleton",
           "load_skeleton", "skeleton_from_bytes",
           "FLAG_ROTATABLE", "FLAG_MOVABLE", "FLAG_VISIBLE", "FLAG_OPERABLE", "FLAG_IK",
           "FLAG_APPEND_ROTATE", "FLAG_APPEND_TRANSLATE", "FLAG_FIXED_AXIS"]


@dataclass
class Skeleton:
    """The bones of an MMD model.

    Parameters
    ----------
    names : list of str
        Japanese bone names, in file order.
    english_names : list of str
        English names ("" where the model has none).
    parents : ndarray, shape (n_bones,), int
        Parent index, -1 for roots.
    rest_positions : ndarray, shape (n_bones, 3), float
        World rest positions in MMD units (1 unit ~ 8 cm; Y up, model faces -Z).
    flags : ndarray, shape (n_bones,), int
        PMX bone flags (``FLAG_*``).
    ik_chains : list of IKChain
    model_name : str
    layers : ndarray, shape (n_bones,), int
        PMX deform layer (bones deform in order of (layer, index)).
    append_parents : ndarray, shape (n_bones,), int
        Source bone of append (付与) rotation/translation, -1 for none.
    append_rates : ndarray, shape (n_bones,), float
        Append rate (may be negative, e.g. shoulder cancel bones).
    """

    names: list
    english_names: list
    parents: np.ndarray
    rest_positions: np.ndarray
    flags: np.ndarray = None
    ik_chains: list = field(default_factory=list)
    model_name: str = ""
    layers: np.ndarray = None
    append_parents: np.ndarray = None
    append_rates: np.ndarray = None
    _index: dict = field(default=None, init=False, repr=False, compare=False)
    _order: list = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        n = len(self.names)
        self.parents = np.asarray(self.parents, dtype=np.int64).reshape(n)
        self.rest_positions = np.asarray(self.rest_positions, dtype=np.float64).reshape(n, 3)
        if self.flags is None:
            self.flags = np.full(n, FLAG_ROTATABLE | FLAG_VISIBLE | FLAG_OPERABLE, dtype=np.int64)
        self.flags = np.asarray(self.flags, dtype=np.int64).reshape(n)
        if self.layers is None:
            self.layers = np.zeros(n, dtype=np.int64)
        self.layers = np.asarray(self.layers, dtype=np.int64).reshape(n)
        if self.append_parents is None:
            self.append_parents = np.full(n, -1, dtype=np.int64)
        self.append_parents = np.asarray(self.append_parents, dtype=np.int64).reshape(n)
        if self.append_rates is None:
            self.append_rates = np.zeros(n)
        self.append_rates = np.asarray(self.append_rates, dtype=np.float64).reshape(n)
        if len(self.english_names) != n:
            raise ParameterError(f"{len(self.english_names)} English names for {n} bones")
        self._index = {}
        for i, name in enumerate(self.names):
            # The first bone of a name wins, as MMD binds VMD keys to the first match.
            self._index.setdefault(name, i)

    @property
    def n_bones(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of bone ``name``; raises KeyError when the skeleton has no such bone."""
        return self._index[name]

    def get(self, name: str, default=None):
        """Index of bone ``name`` or ``default``."""
        return self._index.get(name, default)

    def __contains__(self, name) -> bool:
        return name in self._index

    def deform_order(self) -> list:
        """Bone indices in evaluation order: by (layer, index), parents and append sources first.

        Raises
        ------
        ValueError
            When parents / append sources form a cycle.
        """
        if self._order is not None:
            return self._order
        n = self.n_bones
        deps = [[] for _ in range(n)]
        for i in range(n):
            for d in (self.parents[i], self.append_parents[i]):
                if d >= 0 and d != i:
                    deps[i].append(int(d))
                elif d == i:
                    raise ValueError(f"bone {i} ({self.names[i]!r}) depends on itself")
        preferred = sorted(range(n), key=lambda i: (int(self.layers[i]), i))
        state = np.zeros(n, dtype=np.int8)  # 0 new, 1 on stack, 2 done
        order = []
        for root in preferred:
            if state[root]:
                continue
            stack = [(root, 0)]
            state[root] = 1
            while stack:
                b, k = stack[-1]
                if k < len(deps[b]):
                    stack[-1] = (b, k + 1)
                    d = deps[b][k]
                    if state[d] == 1:
                        raise ValueError(f"bone {b} ({self.names[b]!r}) is in a parent/append cycle")
                    if state[d] == 0:
                        state[d] = 1
                        stack.append((d, 0))
                else:
                    stack.pop()
                    state[b] = 2
                    order.append(b)
        self._order = order
        return order

    def children(self) -> list:
        """List of child index lists, one per bone."""
        ch = [[] for _ in range(self.n_bones)]
        for i, p in enumerate(self.parents):
            if p >= 0:
                ch[p].append(i)
        return ch


# ----------------------------------------------------------------------------- standard skeleton

# Rest positions (MMD units) measured from ../shared/data/models/miku_v2/miku_v2.pmd
# (Animasa's 初音ミク Ver2) and rounded to 0.01. That model has no 全ての親, グルーブ, 腰 or
# 上半身2: 全ての親 sits at the origin, グルーブ at センター, 足IK親 (as in tsumi_miku_v4.pmx)
# on the floor below the ankle, and 上半身2 (28% of the way
# from 上半身 to 首) and 腰 (69% of the way from センター to 上半身) where
# tsumi_miku_v4.pmx puts them relative to the same bones. Unlike tsumi's model there are
# no 腰キャンセル bones: a 腰 rotation swings the legs too (leg IK pulls the feet back).
_STANDARD = [
    # name, parent, rest position
    ("全ての親", None, (0.0, 0.0, 0.0)),
    ("センター", "全ての親", (0.0, 8.0, 0.0)),
    ("グルーブ", "センター", (0.0, 8.0, 0.0)),
    ("腰", "グルーブ", (0.0, 11.66, -0.18)),
    ("上半身", "腰", (0.0, 13.3, -0.26)),
    ("上半身2", "上半身", (0.0, 14.16, -0.19)),
    ("首", "上半身2", (0.0, 16.42, 0.0)),
    ("頭", "首", (0.0, 16.8, 0.0)),
    ("下半身", "腰", (0.0, 13.24, -0.26)),
    ("左肩", "上半身2", (0.14, 16.13, 0.26)),
    ("左腕", "左肩", (0.89, 15.69, 0.32)),
    ("左ひじ", "左腕", (3.59, 14.15, 0.28)),
    ("左手首", "左ひじ", (5.27, 12.73, 0.27)),
    ("右肩", "上半身2", (-0.14, 16.13, 0.26)),
    ("右腕", "右肩", (-0.89, 15.69, 0.32)),
    ("右ひじ", "右腕", (-3.59, 14.15, 0.28)),
    ("右手首", "右ひじ", (-5.27, 12.73, 0.27)),
    ("左足", "下半身", (0.8, 10.75, -0.07)),
    ("左ひざ", "左足", (0.67, 5.93, -0.05)),
    ("左足首", "左ひざ", (0.88, 1.34, 0.0)),
    ("左つま先", "左足首", (0.93, 0.0, -2.46)),
    ("右足", "下半身", (-0.8, 10.75, -0.07)),
    ("右ひざ", "右足", (-0.67, 5.93, -0.05)),
    ("右足首", "右ひざ", (-0.88, 1.34, 0.0)),
    ("右つま先", "右足首", (-0.93, 0.0, -2.46)),
    ("左足IK親", "全ての親", (0.88, 0.0, 0.0)),
    ("左足ＩＫ", "左足IK親", (0.88, 1.34, 0.0)),
    ("左つま先ＩＫ", "左足ＩＫ", (0.93, 0.0, -2.46)),
    ("右足IK親", "全ての親", (-0.88, 0.0, 0.0)),
    ("右足ＩＫ", "右足IK親", (-0.88, 1.34, 0.0)),
    ("右つま先ＩＫ", "右足ＩＫ", (-0.93, 0.0, -2.46)),
]

_KNEE_LIMIT_MIN = (-math.pi, 0.0, 0.0)
_KNEE_LIMIT_MAX = (-math.radians(0.5), 0.0, 0.0)



def skeleton_from_model(bones: ModelBones, path="<memory>") -> Skeleton:
    """Build a :class:`Skeleton` from the bone records a model file holds.

    Parameters
    ----------
    bones : ModelBones
        What :func:`gpchoreo.io.model.read_model` returns.
    path : str or PathLike
        Names the file in error messages.

    Raises
    ------
    InvalidFileError
        When parents or append sources form a cycle (no bone could be posed first).
    """
    sk = Skeleton(names=list(bones.names), english_names=list(bones.english_names),
                  parents=bones.parents, rest_positions=bones.rest_positions, flags=bones.flags,
                  ik_chains=list(bones.ik_chains), model_name=bones.model_name, layers=bones.layers,
                  append_parents=bones.append_parents, append_rates=bones.append_rates)
    try:
        sk.deform_order()
    except ValueError as e:
        raise InvalidFileError(path, str(e), "bones", None) from None
    return sk


def load_skeleton(path) -> Skeleton:
    """The skeleton of a .pmx or .pmd model file (chosen by signature, not extension).

    Raises
    ------
    InvalidFileError
        Missing, empty, truncated or malformed file (names the section and byte offset).
    """
    return skeleton_from_model(read_model(path), path)


def skeleton_from_bytes(data: bytes, path="<memory>") -> Skeleton:
    """:func:`load_skeleton` on the bytes of a model already in memory."""
    return skeleton_from_model(read_model_bytes(data, path), path)


def standard_skeleton() -> Skeleton:
    """A built-in skeleton with the standard MMD bone set and typical rest positions.

    Used when no model is given. Rest positions come from miku_v2.pmd (see ``_STANDARD``);
    leg IK (足ＩＫ: target 足首, links ひざ (limited to bend backwards) and 足, 40
    iterations, 2 rad per step) and toe IK (つま先ＩＫ: target つま先, link 足首, 3
    iterations, 4 rad per step) as in that model.

    Returns
    -------
    Skeleton
    """
    from .bones import alias

    names = [row[0] for row in _STANDARD]
    idx = {n: i for i, n in enumerate(names)}
    parents = [idx[p] if p is not None else -1 for _, p, _ in _STANDARD]
    rest = [row[2] for row in _STANDARD]
    base = FLAG_ROTATABLE | FLAG_VISIBLE | FLAG_OPERABLE
    flags = []
    for n in names:
        f = base
        if n in ("全ての親", "センター", "グルーブ") or "ＩＫ" in n or "IK親" in n:
            f |= FLAG_MOVABLE
        if "ＩＫ" in n:
            f |= FLAG_IK
        flags.append(f)
    chains = []
    for side in ("左", "右"):
        chains.append(IKChain(idx[side + "足ＩＫ"], idx[side + "足首"], [
            IKLink(idx[side + "ひざ"], np.array(_KNEE_LIMIT_MIN), np.array(_KNEE_LIMIT_MAX)),
            IKLink(idx[side + "足"])], 40, 2.0))
    for side in ("左", "右"):
        chains.append(IKChain(idx[side + "つま先ＩＫ"], idx[side + "つま先"],
                              [IKLink(idx[side + "足首"])], 3, 4.0))
    return Skeleton(names, [alias(n) for n in names], np.array(parents), np.array(rest, float),
                    np.array(flags), chains, "standard")
