"""Read the skeleton of a PMD model (Shift-JIS names, optional English names), and its texture names.

The format (little-endian): ``"Pmd"``, version float32, 20-byte name, 256-byte comment (Shift-JIS /
cp932), vertices (38 bytes), faces (uint16), materials (70 bytes), bones (39 bytes), IK list, morphs,
display lists and optionally an English-name extension holding English bone names. PMD bone types are
mapped onto the PMX bone flags.
"""

from __future__ import annotations

import math

import numpy as np

from .model_records import (FLAG_APPEND_ROTATE, FLAG_FIXED_AXIS, FLAG_IK, FLAG_MOVABLE, FLAG_OPERABLE,
                            FLAG_ROTATABLE, FLAG_VISIBLE, ByteReader, IKChain, IKLink, ModelBones, check_index,
                            make_bones, read_file_bytes)

# PMD stores the IK "control weight" in units of 4 radians per step (as MMD and the
# common viewers interpret it); PMX stores the limit angle in radians.
_PMD_ANGLE_UNIT = 4.0
# The knee of a PMD model is recognised by name and may only bend backwards: a rotation
# about the bone's X axis by a negative angle (VMD/MMD raw coordinates), like PMX models'
# typical knee limit of X in [-180 deg, -0.5 deg].
_KNEE_MIN = np.array([-math.pi, 0.0, 0.0])
_KNEE_MAX = np.array([-math.radians(0.5), 0.0, 0.0])


def _sjis(r: ByteReader, raw: bytes, what: str, start: int) -> str:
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
        data = read_file_bytes(path)
    r = ByteReader(data, path)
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
        check_index(r, ik_bone, n_bones, f"IK chain {k} bone", off)
        check_index(r, target, n_bones, f"IK chain {k} target", off)
        ik_links = []
        for lb in links:
            check_index(r, int(lb), n_bones, f"IK chain {k} link", off)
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
    return make_bones(r, names, en_names, parents, rest, flags, [0] * n_bones, chains,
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


def read_pmd_textures(path, data: bytes) -> list[str]:
    """Each material's texture and sphere-map names of a PMD file (``"a.bmp*b.spa"`` split), as stored."""
    r = ByteReader(data, path)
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
    return names
