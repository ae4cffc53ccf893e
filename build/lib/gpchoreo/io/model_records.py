"""The bones of an MMD model as plain records (:class:`ModelBones`, :class:`IKChain`, :class:`IKLink`, the PMX
bone flags), and what the PMX and PMD parsers share: a bounds-checked byte reader, the file read, the
index and parent checks.

Every count and size is checked against the bytes that remain *before* it is used, so a truncated or
hostile file raises :class:`~gpchoreo.errors.InvalidFileError` naming the section and byte offset, never
anything else and never a huge allocation.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InvalidFileError

# PMX bone flags (PMD bone types are mapped onto these by the PMD reader).
FLAG_TAIL_BONE = 0x0001
FLAG_ROTATABLE = 0x0002
FLAG_MOVABLE = 0x0004
FLAG_VISIBLE = 0x0008
FLAG_OPERABLE = 0x0010
FLAG_IK = 0x0020
FLAG_APPEND_LOCAL = 0x0080
FLAG_APPEND_ROTATE = 0x0100
FLAG_APPEND_TRANSLATE = 0x0200
FLAG_FIXED_AXIS = 0x0400
FLAG_LOCAL_AXIS = 0x0800
FLAG_PHYSICS_AFTER = 0x1000
FLAG_EXTERNAL_PARENT = 0x2000

# A hostile model could ask for millions of CCD iterations; MMD models use 3..255.
MAX_IK_ITERATIONS = 1000


@dataclass
class IKLink:
    """One link of an IK chain.

    Parameters
    ----------
    bone : int
        Index of the link bone.
    limit_min, limit_max : ndarray, shape (3,), radians, or None
        Euler angle limits of the link's local rotation (X, Y, Z), None when unlimited.
    """

    bone: int
    limit_min: np.ndarray | None = None
    limit_max: np.ndarray | None = None


@dataclass
class IKChain:
    """An IK chain: move ``links`` so that bone ``target`` reaches bone ``bone``.

    Parameters
    ----------
    bone : int
        The IK bone (e.g. 左足ＩＫ), whose position is the goal.
    target : int
        The effector bone that should reach the goal (e.g. 左足首).
    links : list of IKLink
        From the bone nearest the target towards the root (e.g. 左ひざ, 左足).
    iterations : int
        CCD iterations.
    limit_angle : float
        Largest rotation of one link in one step, radians.
    """

    bone: int
    target: int
    links: list
    iterations: int
    limit_angle: float


@dataclass
class ModelBones:
    """The bones a model file holds, as plain arrays (:mod:`gpchoreo.body.skeleton` builds on it).

    Parameters
    ----------
    names, english_names : list of str, length n_bones
        Bone names in file order ("" where the model has no English name).
    parents : ndarray, shape (n_bones,), int
        Parent index, -1 for roots (checked to be in range).
    rest_positions : ndarray, shape (n_bones, 3), float
        World rest positions in MMD units.
    flags : ndarray, shape (n_bones,), int
        PMX bone flags (``FLAG_*``; PMD bone types are mapped onto them).
    ik_chains : list of IKChain
    model_name : str
    layers : ndarray, shape (n_bones,), int
        Deform layers.
    append_parents : ndarray, shape (n_bones,), int
        Append (付与) source, -1 for none.
    append_rates : ndarray, shape (n_bones,), float
    """

    names: list
    english_names: list
    parents: np.ndarray
    rest_positions: np.ndarray
    flags: np.ndarray
    ik_chains: list = field(default_factory=list)
    model_name: str = ""
    layers: np.ndarray = None
    append_parents: np.ndarray = None
    append_rates: np.ndarray = None

    @property
    def n_bones(self) -> int:
        return len(self.names)


class ByteReader:
    """Bounds-checked little-endian reads from a byte string."""

    def __init__(self, data: bytes, path):
        self.data = data
        self.path = path
        self.pos = 0
        self.section = "header"

    @property
    def remaining(self) -> int:
        return len(self.data) - self.pos

    def fail(self, msg: str, offset: int | None = None):
        raise InvalidFileError(self.path, msg, self.section, self.pos if offset is None else offset)

    def need(self, n: int, what: str):
        if n < 0:
            self.fail(f"{what}: negative size {n}")
        if n > self.remaining:
            self.fail(f"{what} needs {n} bytes but only {self.remaining} remain (file truncated?)")

    def skip(self, n: int, what: str):
        self.need(n, what)
        self.pos += n

    def take(self, n: int, what: str) -> bytes:
        self.need(n, what)
        b = self.data[self.pos:self.pos + n]
        self.pos += n
        return b

    def unpack(self, fmt: str, what: str):
        size = struct.calcsize("<" + fmt)
        self.need(size, what)
        vals = struct.unpack_from("<" + fmt, self.data, self.pos)
        self.pos += size
        return vals

    def u8(self, what):
        return self.unpack("B", what)[0]

    def u16(self, what):
        return self.unpack("H", what)[0]

    def u32(self, what):
        return self.unpack("I", what)[0]

    def i32(self, what):
        return self.unpack("i", what)[0]

    def f32(self, what):
        return self.unpack("f", what)[0]

    def vec3(self, what, finite=True):
        start = self.pos
        v = np.array(self.unpack("3f", what), dtype=np.float64)
        if finite and not np.all(np.isfinite(v)):
            self.fail(f"{what} is not finite: {v.tolist()}", start)
        return v

    def count(self, fmt: str, what: str, min_record: int) -> int:
        """Read a record count and check that ``count * min_record`` bytes remain."""
        start = self.pos
        n = self.unpack(fmt, what + " count")[0]
        if n < 0:
            self.fail(f"{what} count is negative ({n})", start)
        if n * min_record > self.remaining:
            self.fail(f"{what} count {n} needs at least {n * min_record} bytes but only "
                      f"{self.remaining} remain", start)
        return n


def read_file_bytes(path) -> bytes:
    """A model file's bytes; InvalidFileError for a missing, unreadable, empty file or a folder."""
    p = Path(path)
    try:
        if p.is_dir():
            raise InvalidFileError(path, "is a directory, expected a .pmx or .pmd file")
        with open(p, "rb") as f:
            data = f.read()
    except InvalidFileError:
        raise
    except FileNotFoundError:
        raise InvalidFileError(path, "no such file") from None
    except OSError as e:
        raise InvalidFileError(path, f"cannot read: {e.strerror or e}") from None
    if not data:
        raise InvalidFileError(path, "empty file", "header", 0)
    return data


def check_index(r: ByteReader, idx: int, n: int, what: str, offset):
    """InvalidFileError unless bone index ``idx`` (read at byte ``offset``) is in 0 .. n - 1."""
    if not 0 <= idx < n:
        raise InvalidFileError(r.path, f"{what} index {idx} is out of range 0..{n - 1}",
                               r.section, offset)


def make_bones(r, names, en_names, parents, rest, flags, layers, chains, app_parent,
               app_rate, model_name) -> ModelBones:
    """The :class:`ModelBones` of parsed lists, each parent index checked (-1 or another bone)."""
    n = len(names)
    par = np.array(parents, dtype=np.int64).reshape(n)
    for i, p in enumerate(par):
        if p == i or p >= n or p < -1:
            # Some tools write any negative number for "no parent"; accept only -1.
            raise InvalidFileError(r.path, f"bone {i} ({names[i]!r}) has invalid parent index {p}",
                                   r.section, None)
    return ModelBones(
        names=list(names), english_names=list(en_names), parents=par,
        rest_positions=np.array(rest, dtype=np.float64).reshape(n, 3),
        flags=np.array(flags, dtype=np.int64).reshape(n), ik_chains=chains,
        model_name=model_name, layers=np.array(layers, dtype=np.int64).reshape(n),
        append_parents=np.asarray(app_parent, dtype=np.int64).reshape(n),
        append_rates=np.asarray(app_rate, dtype=np.float64).reshape(n))

