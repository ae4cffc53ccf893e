"""Read the skeleton of an MMD model: PMX 2.0/2.1 and PMD.

Only the bones matter to gpchoreo (names, parents, rest positions, flags, IK chains, deform
layers, append/付与 rotation). Vertices, faces, textures, materials and morphs are skipped,
but every count and size is checked against the bytes that remain *before* it is used, so
a truncated or hostile file raises :class:`~gpchoreo.errors.InvalidFileError` naming the
section and byte offset, never anything else and never a huge allocation.

Formats (all little-endian):

* PMX: ``"PMX "``, version float32, globals count uint8 + that many bytes (text encoding
  0 = UTF-16LE / 1 = UTF-8, additional UV count, vertex / texture / material / bone / morph /
  rigid-body index sizes), four texts (name, English name, comment, English comment), then
  vertices, faces, textures, materials, bones. A text is an int32 byte length + bytes.
* PMD: ``"Pmd"``, version float32, 20-byte name, 256-byte comment (Shift-JIS / cp932),
  vertices (38 bytes), faces (uint16), materials (70 bytes), bones (39 bytes), IK list,
  morphs, display lists and optionally an English-name extension holding English bone
  names.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InvalidFileError

__all__ = ["read_model", "read_model_bytes", "read_pmx", "read_pmd", "read_texture_paths", "ModelBones",
           "IKChain", "IKLink"]

# PMX bone flags (PMD bone types are mapped onto these by the reader).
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

# PMD stores the IK "control weight" in units of 4 radians per step (as MMD and the
# common viewers interpret it); PMX stores the limit angle in radians.
_PMD_ANGLE_UNIT = 4.0
# The knee of a PMD model is recognised by name and may only bend backwards: a rotation
# about the bone's X axis by a negative angle (VMD/MMD raw coordinates), like PMX models'
# typical knee limit of X in [-180 deg, -0.5 deg].
_KNEE_MIN = np.array([-math.pi, 0.0, 0.0])
_KNEE_MAX = np.array([-math.radians(0.5), 0.0, 0.0])


class _Reader:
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


# ----------------------------------------------------------------------------- PMX


_IDX_SIGNED = {1: "b", 2: "h", 4: "i"}
_IDX_VERTEX = {1: "B", 2: "H", 4: "i"}


class _PmxReader(_Reader):
    def text(self, what: str) -> str:
        start = self.pos
        n = self.i32(what + " length")
        if n < 0:
            self.fail(f"{what} has negative length {n}", start)
        raw = self.take(n, what)
        try:
            return raw.decode(self.encoding)
        except UnicodeDecodeError as e:
            self.fail(f"{what} is not valid {self.encoding}: {e.reason} at byte {e.start}", start)

    def skip_text(self, what: str):
        start = self.pos
        n = self.i32(what + " length")
        if n < 0:
            self.fail(f"{what} has negative length {n}", start)
        self.skip(n, what)

    def bone_index(self, what: str) -> int:
        return self.unpack(_IDX_SIGNED[self.bone_size], what)[0]


def read_pmx(path, data: bytes | None = None) -> ModelBones:
    """Read the skeleton of a PMX 2.0/2.1 model.

    Parameters
    ----------
    path : str or os.PathLike
        The file (used for messages; read unless ``data`` is given).
    data : bytes, optional
        The file's bytes.

    Returns
    -------
    ModelBones
    """
    if data is None:
        data = _read_bytes(path)
    r, version, sizes, model_name, _ = _pmx_through_textures(path, data, keep=False)
    return _pmx_rest(r, version, sizes, model_name)


def _pmx_through_textures(path, data: bytes, keep: bool = True):
    """Read a PMX file from its header through its texture table.

    Returns the reader (positioned at the materials), the version, the index sizes, the model
    name and the texture paths as the file stores them (empty unless ``keep``: the skeleton
    reader skips them undecoded).
    """
    r = _PmxReader(data, path)
    sig = r.take(4, "signature")
    if sig != b"PMX ":
        r.fail(f"not a PMX file: signature {sig!r}, expected b'PMX '", 0)
    version = r.f32("version")
    if not (math.isfinite(version) and 1.95 <= version <= 2.15):
        r.fail(f"unsupported PMX version {version} (expected 2.0 or 2.1)", 4)
    gstart = r.pos
    n_globals = r.u8("globals count")
    if n_globals < 8:
        r.fail(f"globals count {n_globals} < 8", gstart)
    g = r.take(n_globals, "globals")
    if g[0] not in (0, 1):
        r.fail(f"text encoding {g[0]} is neither 0 (UTF-16LE) nor 1 (UTF-8)", gstart + 1)
    r.encoding = "utf-16-le" if g[0] == 0 else "utf-8"
    n_uv = g[1]
    if n_uv > 4:
        r.fail(f"additional UV count {n_uv} > 4", gstart + 2)
    sizes = {}
    for k, name in enumerate(("vertex", "texture", "material", "bone", "morph", "rigid body")):
        s = g[2 + k]
        if s not in (1, 2, 4):
            r.fail(f"{name} index size {s} is not 1, 2 or 4", gstart + 3 + k)
        sizes[name] = s
    r.bone_size = sizes["bone"]
    r.section = "model info"
    model_name = r.text("model name")
    r.text("English model name")
    r.skip_text("comment")
    r.skip_text("English comment")

    # Vertices: variable size because of the weight-deform type.
    r.section = "vertices"
    bsz = sizes["bone"]
    fixed = 32 + 16 * n_uv
    weight_size = {0: bsz, 1: 2 * bsz + 4, 2: 4 * bsz + 16, 3: 2 * bsz + 4 + 36, 4: 4 * bsz + 16}
    n_vert = r.count("i", "vertex", fixed + 1 + bsz + 4)
    data_len = len(data)
    pos = r.pos
    for i in range(n_vert):
        p = pos + fixed
        if p >= data_len:
            r.pos = pos
            r.fail(f"vertex {i} of {n_vert} is truncated")
        wt = data[p]
        ws = weight_size.get(wt)
        if ws is None or (wt == 4 and version < 2.05):
            r.pos = p
            r.fail(f"vertex {i}: unknown weight deform type {wt}")
        pos = p + 1 + ws + 4
        if pos > data_len:
            r.pos = p
            r.fail(f"vertex {i} of {n_vert} is truncated")
    r.pos = pos

    r.section = "faces"
    n_face = r.count("i", "face index", sizes["vertex"])
    r.skip(n_face * sizes["vertex"], "face indices")

    r.section = "textures"
    n_tex = r.count("i", "texture", 4)
    textures = []
    for i in range(n_tex):
        if keep:
            textures.append(r.text(f"texture {i} path"))
        else:
            r.skip_text(f"texture {i} path")
    return r, version, sizes, model_name, textures


def _pmx_rest(r: _PmxReader, version: float, sizes: dict, model_name: str) -> ModelBones:
    """Read a PMX file's materials (skipped) and bones, from where the texture table ends."""
    bsz = sizes["bone"]
    r.section = "materials"
    tsz = sizes["texture"]
    n_mat = r.count("i", "material", 8 + 16 + 12 + 4 + 12 + 1 + 16 + 4 + 2 * tsz + 2 + 1 + 4 + 4)
    for i in range(n_mat):
        r.skip_text(f"material {i} name")
        r.skip_text(f"material {i} English name")
        r.skip(16 + 12 + 4 + 12 + 1 + 16 + 4 + 2 * tsz + 1, f"material {i}")
        shared_toon = r.u8(f"material {i} toon flag")
        r.skip(1 if shared_toon else tsz, f"material {i} toon")
        r.skip_text(f"material {i} memo")
        r.skip(4, f"material {i} face count")

    r.section = "bones"
    n_bones = r.count("i", "bone", 8 + 12 + bsz + 4 + 2 + bsz)
    names, en_names, parents, rest, flags, layers = [], [], [], [], [], []
    app_parent = np.full(n_bones, -1, dtype=np.int64)
    app_rate = np.zeros(n_bones)
    ik_raw = []
    for i in range(n_bones):
        start = r.pos
        names.append(r.text(f"bone {i} name"))
        en_names.append(r.text(f"bone {i} English name"))
        rest.append(r.vec3(f"bone {i} position"))
        parents.append(r.bone_index(f"bone {i} parent"))
        layers.append(r.i32(f"bone {i} deform layer"))
        f = r.u16(f"bone {i} flags")
        flags.append(f)
        if f & 0x0001:
            r.bone_index(f"bone {i} tail bone")
        else:
            r.skip(12, f"bone {i} tail offset")
        if f & (FLAG_APPEND_ROTATE | FLAG_APPEND_TRANSLATE):
            app_parent[i] = r.bone_index(f"bone {i} append parent")
            rate = r.f32(f"bone {i} append rate")
            if not math.isfinite(rate):
                r.fail(f"bone {i} append rate is not finite")
            app_rate[i] = rate
        if f & FLAG_FIXED_AXIS:
            r.vec3(f"bone {i} fixed axis")
        if f & 0x0800:
            r.skip(24, f"bone {i} local axes")
        if f & 0x2000:
            r.skip(4, f"bone {i} external parent key")
        if f & FLAG_IK:
            ikstart = r.pos
            target = r.bone_index(f"bone {i} IK target")
            loops = r.i32(f"bone {i} IK loop count")
            limit = r.f32(f"bone {i} IK limit angle")
            if loops < 0 or not math.isfinite(limit):
                r.fail(f"bone {i} IK loop count {loops} / limit angle {limit} invalid", ikstart)
            n_links = r.count("i", f"bone {i} IK link", bsz + 1)
            links = []
            for k in range(n_links):
                lb = r.bone_index(f"bone {i} IK link {k}")
                has_limit = r.u8(f"bone {i} IK link {k} limit flag")
                lo = hi = None
                if has_limit:
                    lo = r.vec3(f"bone {i} IK link {k} lower limit")
                    hi = r.vec3(f"bone {i} IK link {k} upper limit")
                links.append((lb, lo, hi))
            ik_raw.append((i, target, links, loops, limit, ikstart))
        _ = start
    r.section = "bones"
    chains = []
    for i, target, links, loops, limit, off in ik_raw:
        _check_index(r, target, n_bones, f"bone {i} IK target", off)
        ik_links = []
        for lb, lo, hi in links:
            _check_index(r, lb, n_bones, f"bone {i} IK link", off)
            if lo is not None:
                lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
            ik_links.append(IKLink(lb, lo, hi))
        chains.append(IKChain(i, target, ik_links, loops, float(limit)))
    for i, a in enumerate(app_parent):
        if a != -1:
            _check_index(r, int(a), n_bones, f"bone {i} append parent", None)
    return _make_bones(r, names, en_names, parents, rest, flags, layers, chains,
                          app_parent, app_rate, model_name)


def _check_index(r: _Reader, idx: int, n: int, what: str, offset):
    if not 0 <= idx < n:
        raise InvalidFileError(r.path, f"{what} index {idx} is out of range 0..{n - 1}",
                               r.section, offset)


def _make_bones(r, names, en_names, parents, rest, flags, layers, chains, app_parent,
                   app_rate, model_name) -> ModelBones:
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


# ----------------------------------------------------------------------------- PMD


def _sjis(r: _Reader, raw: bytes, what: str, start: int) -> str:
    raw = raw.split(b"\0", 1)[0]
    try:
        return raw.decode("cp932")
    except UnicodeDecodeError as e:
        r.fail(f"{what} is not valid Shift-JIS: {e.reason} at byte {e.start}", start)


def read_pmd(path, data: bytes | None = None) -> ModelBones:
    """Read the skeleton of a PMD model (Shift-JIS names, optional English names).

    Parameters
    ----------
    path : str or os.PathLike
    data : bytes, optional
        The file's bytes (read from ``path`` when not given).

    Returns
    -------
    ModelBones
    """
    if data is None:
        data = _read_bytes(path)
    r = _Reader(data, path)
    sig = r.take(3, "signature")
    if sig != b"Pmd":
        r.fail(f"not a PMD file: signature {sig!r}, expected b'Pmd'", 0)
    version = r.f32("version")
    if not math.isfinite(version):
        r.fail(f"version {version} is not finite", 3)
    start = r.pos
    model_name = _sjis(r, r.take(20, "model name"), "model name", start)
    r.skip(256, "comment")

    r.section = "vertices"
    n = r.count("I", "vertex", 38)
    r.skip(38 * n, "vertices")
    r.section = "faces"
    n = r.count("I", "face index", 2)
    r.skip(2 * n, "face indices")
    r.section = "materials"
    n = r.count("I", "material", 70)
    r.skip(70 * n, "materials")

    r.section = "bones"
    n_bones = r.count("H", "bone", 39)
    names, parents, rest, flags = [], [], [], []
    app_parent = np.full(n_bones, -1, dtype=np.int64)
    app_rate = np.zeros(n_bones)
    for i in range(n_bones):
        start = r.pos
        names.append(_sjis(r, r.take(20, f"bone {i} name"), f"bone {i} name", start))
        parent, tail, btype, ik_parent = r.unpack("HHBH", f"bone {i}")
        parents.append(-1 if parent == 0xFFFF else parent)
        rest.append(r.vec3(f"bone {i} position"))
        f = _PMD_TYPE_FLAGS.get(btype)
        if f is None:
            r.fail(f"bone {i}: unknown PMD bone type {btype}", start + 24)
        flags.append(f)
        # 回転影響下 (5): rotation copied from the bone in the IK field; 回転連動 (9): rotation
        # follows the bone in the tail field by ik_parent percent.
        if btype == 5 and ik_parent < n_bones:
            app_parent[i] = ik_parent
            app_rate[i] = 1.0
            flags[-1] |= FLAG_APPEND_ROTATE
        elif btype == 9 and tail < n_bones:
            app_parent[i] = tail
            app_rate[i] = ik_parent / 100.0
            flags[-1] |= FLAG_APPEND_ROTATE

    r.section = "IK"
    n_ik = r.count("H", "IK chain", 11)
    chains = []
    for k in range(n_ik):
        off = r.pos
        ik_bone, target, n_links, loops, weight = r.unpack("HHBHf", f"IK chain {k}")
        raw = r.take(2 * n_links, f"IK chain {k} links")
        links = np.frombuffer(raw, dtype="<u2").astype(np.int64)
        if not math.isfinite(weight):
            r.fail(f"IK chain {k} control weight is not finite", off + 7)
        _check_index(r, ik_bone, n_bones, f"IK chain {k} bone", off)
        _check_index(r, target, n_bones, f"IK chain {k} target", off)
        ik_links = []
        for lb in links:
            _check_index(r, int(lb), n_bones, f"IK chain {k} link", off)
            if "ひざ" in names[lb]:
                ik_links.append(IKLink(int(lb), _KNEE_MIN.copy(), _KNEE_MAX.copy()))
            else:
                ik_links.append(IKLink(int(lb), None, None))
        flags[ik_bone] |= FLAG_IK
        chains.append(IKChain(ik_bone, target, ik_links, loops, float(weight) * _PMD_ANGLE_UNIT))

    en_names = [""] * n_bones
    # Morphs, display lists and the English extension: old files stop anywhere after the IK
    # list; a file that ends exactly here has no English names.
    if r.remaining:
        r.section = "morphs"
        n_morph = r.count("H", "morph", 25)
        for k in range(n_morph):
            r.skip(20, f"morph {k} name")
            nv = r.u32(f"morph {k} vertex count")
            r.skip(1, f"morph {k} type")
            r.skip(16 * nv, f"morph {k} vertices")
        r.section = "display lists"
        n = r.count("B", "morph display", 2)
        r.skip(2 * n, "morph display list")
        n_frames = r.count("B", "bone display frame name", 50)
        r.skip(50 * n_frames, "bone display frame names")
        n = r.count("I", "bone display", 3)
        r.skip(3 * n, "bone display list")
        if r.remaining:
            r.section = "English names"
            has_en = r.u8("English flag")
            if has_en:
                r.skip(20 + 256, "English model name and comment")
                r.need(20 * n_bones, "English bone names")
                for i in range(n_bones):
                    start = r.pos
                    en_names[i] = _sjis(r, r.take(20, f"English bone {i} name"),
                                        f"English bone {i} name", start)
    r.section = "bones"
    return _make_bones(r, names, en_names, parents, rest, flags, [0] * n_bones, chains,
                          app_parent, app_rate, model_name)


_BASE = FLAG_ROTATABLE | FLAG_VISIBLE | FLAG_OPERABLE
_PMD_TYPE_FLAGS = {
    0: _BASE,                            # rotate
    1: _BASE | FLAG_MOVABLE,             # rotate + move
    2: _BASE | FLAG_MOVABLE | FLAG_IK,   # IK
    3: _BASE,                            # unknown
    4: _BASE,                            # under IK
    5: FLAG_ROTATABLE | FLAG_VISIBLE,    # under rotation (append)
    6: FLAG_ROTATABLE,                   # IK target
    7: FLAG_ROTATABLE,                   # invisible
    8: _BASE | FLAG_FIXED_AXIS,          # twist
    9: FLAG_ROTATABLE,                   # rotation follows
}


# ----------------------------------------------------------------------------- entry


def _read_bytes(path) -> bytes:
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


def read_model(path) -> ModelBones:
    """Read the skeleton of a .pmx or .pmd model (chosen by signature, not extension).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    ModelBones
        Bones in file order, world rest positions in MMD units.

    Raises
    ------
    InvalidFileError
        Missing, empty, truncated or malformed file (names the section and byte offset).
    """
    return read_model_bytes(_read_bytes(path), path)


def read_model_bytes(data: bytes, path="<memory>") -> ModelBones:
    """:func:`read_model` on bytes already in memory (``path`` names them in messages)."""
    if not data:
        raise InvalidFileError(path, "empty file", "header", 0)
    if data[:4] == b"PMX ":
        return read_pmx(path, data)
    if data[:3] == b"Pmd":
        return read_pmd(path, data)
    raise InvalidFileError(path, f"not a PMX or PMD model: signature {data[:4]!r}", "header", 0)



def read_texture_paths(path) -> list[str]:
    """The texture files a .pmx or .pmd model names, as stored (relative to the model's folder).

    PMX: the texture table. PMD: each material's texture and sphere-map names (``"a.bmp*b.spa"``).
    Paths keep the file's separators (often ``\\``); resolving and checking them is the caller's job.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    list of str
        Distinct non-empty paths in file order.

    Raises
    ------
    InvalidFileError
        Missing, truncated or malformed file.
    """
    data = _read_bytes(path)
    if data[:4] == b"PMX ":
        names = _pmx_through_textures(path, data)[4]
    elif data[:3] == b"Pmd":
        r = _Reader(data, path)
        r.skip(3 + 4 + 20 + 256, "header")
        r.section = "vertices"
        r.skip(38 * r.count("I", "vertex", 38), "vertices")
        r.section = "faces"
        r.skip(2 * r.count("I", "face index", 2), "face indices")
        r.section = "materials"
        names = []
        for i in range(r.count("I", "material", 70)):
            start = r.pos
            raw = r.take(70, f"material {i}")[50:].split(b"\0", 1)[0]
            names.extend(_sjis(r, raw, f"material {i} texture", start + 50).split("*"))
    else:
        raise InvalidFileError(path, f"not a PMX or PMD model: signature {data[:4]!r}", "header", 0)
    return list(dict.fromkeys(n for n in names if n.strip()))
