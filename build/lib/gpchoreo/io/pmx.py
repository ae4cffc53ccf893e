"""Read the skeleton of a PMX 2.0/2.1 model, and its texture table.

Only the bones matter to gpchoreo (names, parents, rest positions, flags, IK chains, deform layers,
append/付与 rotation); vertices, faces, materials and morphs are skipped, checked
(:class:`~gpchoreo.io.model_records.ByteReader`). The texture table is decoded only for the web viewer.

The format (little-endian): ``"PMX "``, version float32, globals count uint8 + that many bytes (text
encoding 0 = UTF-16LE / 1 = UTF-8, additional UV count, vertex / texture / material / bone / morph /
rigid-body index sizes), four texts (name, English name, comment, English comment), then vertices, faces,
textures, materials, bones. A text is an int32 byte length + bytes.
"""

from __future__ import annotations

import math

import numpy as np

from .model_records import (FLAG_APPEND_ROTATE, FLAG_APPEND_TRANSLATE, FLAG_FIXED_AXIS, FLAG_IK, ByteReader,
                            IKChain, IKLink, ModelBones, check_index, make_bones, read_file_bytes)

_IDX_SIGNED = {1: "b", 2: "h", 4: "i"}


class _PmxReader(ByteReader):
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
        data = read_file_bytes(path)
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
        check_index(r, target, n_bones, f"bone {i} IK target", off)
        ik_links = []
        for lb, lo, hi in links:
            check_index(r, lb, n_bones, f"bone {i} IK link", off)
            if lo is not None:
                lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
            ik_links.append(IKLink(lb, lo, hi))
        chains.append(IKChain(i, target, ik_links, loops, float(limit)))
    for i, a in enumerate(app_parent):
        if a != -1:
            check_index(r, int(a), n_bones, f"bone {i} append parent", None)
    return make_bones(r, names, en_names, parents, rest, flags, layers, chains,
                      app_parent, app_rate, model_name)


def read_pmx_textures(path, data: bytes) -> list[str]:
    """The texture paths of a PMX file's texture table, as the file stores them (``data``: its bytes)."""
    return _pmx_through_textures(path, data)[4]
