"""Reading and writing MikuMikuDance motion files (.vmd), the whole format, byte-exact.

Layout (little endian, no padding)::

    header      30-byte signature + model name (20 bytes, or 10 in the old "file" format)
    u32 n_bone  n_bone  x 111 bytes: name[15] frame:u32 pos:f32[3] quat:f32[4] (x y z w) interp:u8[64]
    u32 n_morph n_morph x  23 bytes: name[15] frame:u32 weight:f32
    u32 n_cam   n_cam   x  61 bytes: frame:u32 distance:f32 pos:f32[3] rot:f32[3] interp:u8[24]
                                     view_angle:u32 perspective:u8
    u32 n_light n_light x  28 bytes: frame:u32 rgb:f32[3] xyz:f32[3]
    u32 n_shdw  n_shdw  x   9 bytes: frame:u32 mode:u8 distance:f32
    u32 n_ik    n_ik    x variable:  frame:u32 show:u8 n:u32 then n x (name[20] on:u8)

Every section after the header may be missing (old writers stop after the bone or camera
section). :class:`VmdMotion` remembers how many section counts were present and any bytes
after the last section, so ``vmd_to_bytes(read_vmd(f)) == bytes(f)``.

Names are Shift-JIS (decoded as cp932) and end at the first NUL; MMD leaves junk after
the NUL, so the raw name bytes are kept in the record arrays and written back unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .atomic import atomic_write
from ..errors import InvalidFileError, ParameterError

SIGNATURE_V2 = b"Vocaloid Motion Data 0002"
SIGNATURE_V1 = b"Vocaloid Motion Data file"
SIGNATURE_SIZE = 30

BONE_DTYPE = np.dtype([
    ("name", "V15"), ("frame", "<u4"), ("position", "<f4", (3,)),
    ("quaternion", "<f4", (4,)), ("interpolation", "u1", (64,))])
MORPH_DTYPE = np.dtype([("name", "V15"), ("frame", "<u4"), ("weight", "<f4")])
CAMERA_DTYPE = np.dtype([
    ("frame", "<u4"), ("distance", "<f4"), ("position", "<f4", (3,)), ("rotation", "<f4", (3,)),
    ("interpolation", "u1", (24,)), ("view_angle", "<u4"), ("perspective", "u1")])
LIGHT_DTYPE = np.dtype([("frame", "<u4"), ("color", "<f4", (3,)), ("direction", "<f4", (3,))])
SHADOW_DTYPE = np.dtype([("frame", "<u4"), ("mode", "u1"), ("distance", "<f4")])

assert BONE_DTYPE.itemsize == 111 and MORPH_DTYPE.itemsize == 23
assert CAMERA_DTYPE.itemsize == 61 and LIGHT_DTYPE.itemsize == 28 and SHADOW_DTYPE.itemsize == 9

#: The fixed-size sections in file order: (attribute, section name, dtype).
FIXED_SECTIONS = (
    ("bone_keys", "bone keyframes", BONE_DTYPE),
    ("morph_keys", "morph keyframes", MORPH_DTYPE),
    ("camera_keys", "camera keyframes", CAMERA_DTYPE),
    ("light_keys", "light keyframes", LIGHT_DTYPE),
    ("shadow_keys", "self-shadow keyframes", SHADOW_DTYPE),
)
SECTION_NAMES = [s[1] for s in FIXED_SECTIONS] + ["show/IK keyframes"]

#: The interpolation block MMD writes for a linear key: every curve (20, 20, 107, 107).
LINEAR_ROW = np.array([20] * 8 + [107] * 8, dtype=np.uint8)


def _linear_block() -> np.ndarray:
    # Rows 1..3 are row 0 shifted left by 1..3 bytes, zero-filled, as MMD writes them.
    block = np.zeros((4, 16), dtype=np.uint8)
    for r in range(4):
        block[r, :16 - r] = LINEAR_ROW[r:]
    return block.reshape(64)


LINEAR_INTERPOLATION = _linear_block()
#: Linear camera curves: 6 curves (x, y, z, rotation, distance, view angle) x (x1, x2, y1, y2).
LINEAR_CAMERA_INTERPOLATION = np.array([20, 107, 20, 107] * 6, dtype=np.uint8)


def decode_name(raw: bytes) -> str:
    """A Shift-JIS name cut at the first NUL, decoded as cp932.

    A multi-byte character cut by the fixed field width is dropped; any other undecodable
    byte becomes U+FFFD (names of real files are kept as raw bytes anyway).
    """
    raw = bytes(raw).split(b"\0", 1)[0]
    try:
        return raw.decode("cp932")
    except UnicodeDecodeError as exc:
        if exc.end == len(raw):  # a lead byte cut at the field end
            try:
                return raw[:exc.start].decode("cp932")
            except UnicodeDecodeError:
                pass
        return raw.decode("cp932", errors="replace")


def encode_name(name: str, size: int, what: str = "name") -> bytes:
    """``name`` as cp932, cut on a character boundary to fit ``size`` bytes, NUL-padded."""
    try:
        data = name.encode("cp932")
    except UnicodeEncodeError as exc:
        raise ParameterError(f"{what} {name!r} cannot be written in Shift-JIS: {exc.reason}") from None
    if len(data) > size:
        out = b""
        for ch in name:
            b = ch.encode("cp932")
            if len(out) + len(b) > size:
                break
            out += b
        data = out
    return data.ljust(size, b"\0")


@dataclass
class ShowIkKey:
    """One show/IK keyframe: model visibility and the on/off state of named IK bones."""

    frame: int
    show: int
    ik: list = field(default_factory=list)  # list of (raw 20-byte name, on:int)

    def ik_states(self) -> dict:
        """``{ik bone name: bool}``."""
        return {decode_name(n): bool(on) for n, on in self.ik}


def _empty(dtype) -> np.ndarray:
    return np.zeros(0, dtype=dtype)


@dataclass
class VmdMotion:
    """The contents of a .vmd file.

    Attributes
    ----------
    signature : bytes
        The 30 raw signature bytes (``SIGNATURE_V2`` or ``SIGNATURE_V1``, NUL-padded).
    model_name_raw : bytes
        The raw model name field (20 bytes, 10 in the old format).
    bone_keys : ndarray of BONE_DTYPE, shape (n_bone_keys,)
        Fields ``name`` (raw 15 bytes), ``frame``, ``position`` (3,), ``quaternion`` (4,) xyzw,
        ``interpolation`` (64,) uint8.
    morph_keys, camera_keys, light_keys, shadow_keys : structured ndarrays
        See the module docstring for their fields.
    show_ik_keys : list of ShowIkKey
    n_sections : int
        How many section counts the file had (0..6); sections beyond are absent and not written.
    trailing : bytes
        Bytes after the last section, written back unchanged.
    """

    signature: bytes = SIGNATURE_V2.ljust(SIGNATURE_SIZE, b"\0")
    model_name_raw: bytes = b"\0" * 20
    bone_keys: np.ndarray = field(default_factory=lambda: _empty(BONE_DTYPE))
    morph_keys: np.ndarray = field(default_factory=lambda: _empty(MORPH_DTYPE))
    camera_keys: np.ndarray = field(default_factory=lambda: _empty(CAMERA_DTYPE))
    light_keys: np.ndarray = field(default_factory=lambda: _empty(LIGHT_DTYPE))
    shadow_keys: np.ndarray = field(default_factory=lambda: _empty(SHADOW_DTYPE))
    show_ik_keys: list = field(default_factory=list)
    n_sections: int = 6
    trailing: bytes = b""

    # -- header ---------------------------------------------------------------------
    @property
    def version(self) -> str:
        """``"0002"`` (20-byte model name) or ``"file"`` (the old format, 10-byte name)."""
        return "file" if self.signature.startswith(SIGNATURE_V1) else "0002"

    @property
    def model_name(self) -> str:
        return decode_name(self.model_name_raw)

    # -- bones ----------------------------------------------------------------------
    def bone_name_keys(self) -> np.ndarray:
        """Per bone key, its name bytes cut at the first NUL (as a fixed-width bytes array).

        Returns
        -------
        ndarray of dtype S15, shape (n_bone_keys,)
        """
        # Viewing V15 as S15 drops everything after the first NUL when comparing, which is
        # not what we want (junk after a NUL must not make two names differ) -> cut explicitly.
        raw = np.ascontiguousarray(self.bone_keys["name"]).view("u1").reshape(-1, 15) if len(self.bone_keys) else \
            np.zeros((0, 15), np.uint8)
        nul = raw == 0
        first = np.where(nul.any(1), nul.argmax(1), 15)
        cut = np.where(np.arange(15)[None, :] < first[:, None], raw, 0).astype(np.uint8)
        return np.ascontiguousarray(cut).view("S15").reshape(-1)

    @property
    def bone_names(self) -> list[str]:
        """Decoded names of the bones with keys, unique, in order of first appearance."""
        return list(self.bone_key_counts())

    def keys_for_bone(self, name: str) -> np.ndarray:
        """The bone keys of ``name`` in file order (structured array)."""
        names = self._decoded_index()
        return self.bone_keys[np.array([n == name for n in names], dtype=bool)] \
            if len(self.bone_keys) else self.bone_keys

    def _decoded_index(self):
        keys = self.bone_name_keys()
        uniq, inv = np.unique(keys, return_inverse=True)
        names = [decode_name(u) for u in uniq]
        return [names[i] for i in inv]

    def bone_key_counts(self) -> dict:
        """``{bone name: number of keys}`` in order of first appearance."""
        keys = self.bone_name_keys()
        uniq, first, counts = np.unique(keys, return_index=True, return_counts=True)
        out: dict = {}
        # two raw names can decode alike (a cut multi-byte character): one bone
        for i in np.argsort(first):
            name = decode_name(uniq[i])
            out[name] = out.get(name, 0) + int(counts[i])
        return out

    # -- timing ---------------------------------------------------------------------
    @property
    def last_frame(self) -> int:
        """The largest key frame number over all sections (0 when empty)."""
        last = 0
        for attr, _, _ in FIXED_SECTIONS:
            arr = getattr(self, attr)
            if len(arr):
                last = max(last, int(arr["frame"].max()))
        for k in self.show_ik_keys:
            last = max(last, int(k.frame))
        return last

    @property
    def n_frames(self) -> int:
        """``last_frame + 1``: the number of 30 fps frames the motion spans from frame 0."""
        return self.last_frame + 1

    @property
    def duration(self) -> float:
        """Time of the last key in seconds (30 fps)."""
        return self.last_frame / 30.0

    def counts(self) -> dict:
        """``{section name: number of records}``, None for an absent section."""
        out = {}
        for i, name in enumerate(SECTION_NAMES):
            if i >= self.n_sections:
                out[name] = None
            elif i < len(FIXED_SECTIONS):
                out[name] = len(getattr(self, FIXED_SECTIONS[i][0]))
            else:
                out[name] = len(self.show_ik_keys)
        return out


# ---------------------------------------------------------------------------------------
# reading

def read_vmd(path) -> VmdMotion:
    """Read a .vmd file.

    Raises
    ------
    InvalidFileError
        Missing file, a directory, a wrong signature, a truncated file, a count that
        needs more bytes than remain, or a NaN/inf value; the message names the file,
        the section and the byte offset.
    """
    p = Path(path)
    if p.is_dir():
        raise InvalidFileError(p, "is a directory, not a .vmd file")
    if not p.exists():
        raise InvalidFileError(p, "no such file")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise InvalidFileError(p, f"cannot read: {exc.strerror}") from None
    return read_vmd_bytes(data, p)


def _check_finite(path, arr, dtype, section, start):
    if len(arr) == 0:
        return
    for fname in dtype.names:
        base = dtype.fields[fname][0].base
        if base.kind != "f":
            continue
        vals = arr[fname].reshape(len(arr), -1)
        bad = ~np.isfinite(vals)
        if bad.any():
            rec, col = np.argwhere(bad)[0]
            off = start + int(rec) * dtype.itemsize + dtype.fields[fname][1] + int(col) * 4
            raise InvalidFileError(path, f"record {int(rec)}: {fname} is {vals[rec, col]}",
                                   section, off)


# Sections every .vmd holds: the bone keys. MMD also always writes the morph count, but older
# exporters stop after the bones; camera, light, shadow and IK sections are optional.
REQUIRED_SECTIONS = 1


def read_vmd_bytes(data: bytes, path="<memory>") -> VmdMotion:
    """Parse the bytes of a .vmd file (see :func:`read_vmd`)."""
    data = bytes(data)
    size = len(data)
    if size == 0:
        raise InvalidFileError(path, "empty file", "header", 0)
    sig = data[:SIGNATURE_SIZE]
    if sig.startswith(SIGNATURE_V2):
        name_size = 20
    elif sig.startswith(SIGNATURE_V1):
        name_size = 10
    else:
        raise InvalidFileError(path, f"not a VMD file: signature {sig[:25]!r}", "header", 0)
    pos = SIGNATURE_SIZE + name_size
    if size < pos:
        raise InvalidFileError(path, f"header needs {pos} bytes, file has {size}", "header", 0)
    vmd = VmdMotion(signature=sig, model_name_raw=data[SIGNATURE_SIZE:pos], n_sections=0)

    for i, (attr, section, dtype) in enumerate(FIXED_SECTIONS):
        if pos == size:
            if i < REQUIRED_SECTIONS:
                # MMD and every exporter write the bone count (0 when empty): a file that ends right
                # after its header was cut short, not a valid empty motion.
                raise InvalidFileError(path, f"truncated: the file ends after its header, before the "
                                       f"{section} count", section, pos)
            return vmd
        if size - pos < 4:
            raise InvalidFileError(path, f"truncated record count ({size - pos} of 4 bytes)", section, pos)
        count = int.from_bytes(data[pos:pos + 4], "little")
        pos += 4
        need = count * dtype.itemsize
        if need > size - pos:
            raise InvalidFileError(
                path, f"count {count} needs {need} bytes but only {size - pos} remain", section, pos - 4)
        arr = np.frombuffer(data, dtype=dtype, count=count, offset=pos).copy()
        _check_finite(path, arr, dtype, section, pos)
        setattr(vmd, attr, arr)
        vmd.n_sections = i + 1
        pos += need

    if pos == size:
        return vmd
    section = SECTION_NAMES[-1]
    if size - pos < 4:
        raise InvalidFileError(path, f"truncated record count ({size - pos} of 4 bytes)", section, pos)
    count = int.from_bytes(data[pos:pos + 4], "little")
    pos += 4
    if count * 9 > size - pos:  # each record is at least 9 bytes
        raise InvalidFileError(
            path, f"count {count} needs at least {count * 9} bytes but only {size - pos} remain",
            section, pos - 4)
    keys = []
    for r in range(count):
        if size - pos < 9:
            raise InvalidFileError(path, f"record {r} truncated", section, pos)
        frame = int.from_bytes(data[pos:pos + 4], "little")
        show = data[pos + 4]
        n_ik = int.from_bytes(data[pos + 5:pos + 9], "little")
        pos += 9
        if n_ik * 21 > size - pos:
            raise InvalidFileError(
                path, f"record {r}: {n_ik} IK states need {n_ik * 21} bytes but only {size - pos} remain",
                section, pos - 4)
        ik = [(data[pos + 21 * j:pos + 21 * j + 20], data[pos + 21 * j + 20]) for j in range(n_ik)]
        pos += 21 * n_ik
        keys.append(ShowIkKey(frame, show, ik))
    vmd.show_ik_keys = keys
    vmd.n_sections = 6
    vmd.trailing = data[pos:]
    return vmd


# ---------------------------------------------------------------------------------------
# writing

def vmd_to_bytes(vmd: VmdMotion) -> bytes:
    """Serialise ``vmd`` (the inverse of :func:`read_vmd_bytes`)."""
    name_size = 10 if vmd.version == "file" else 20
    if len(vmd.signature) != SIGNATURE_SIZE or len(vmd.model_name_raw) != name_size:
        raise ParameterError(f"VMD header must be {SIGNATURE_SIZE} + {name_size} bytes")
    parts = [bytes(vmd.signature), bytes(vmd.model_name_raw)]
    for i, (attr, section, dtype) in enumerate(FIXED_SECTIONS):
        if i >= vmd.n_sections:
            return b"".join(parts)
        arr = np.ascontiguousarray(getattr(vmd, attr), dtype=dtype)
        parts.append(len(arr).to_bytes(4, "little"))
        parts.append(arr.tobytes())
    if vmd.n_sections < 6:
        return b"".join(parts)
    parts.append(len(vmd.show_ik_keys).to_bytes(4, "little"))
    for k in vmd.show_ik_keys:
        parts.append(int(k.frame).to_bytes(4, "little") + bytes([int(k.show)])
                     + len(k.ik).to_bytes(4, "little"))
        for name, on in k.ik:
            name = bytes(name)
            if len(name) != 20:
                name = encode_name(decode_name(name), 20) if isinstance(name, bytes) else name
            parts.append(name + bytes([int(on)]))
    parts.append(bytes(vmd.trailing))
    return b"".join(parts)


def write_vmd(vmd: VmdMotion, path, inputs=()) -> None:
    """Write ``vmd`` to ``path`` atomically (never over one of ``inputs``)."""
    data = vmd_to_bytes(vmd)
    with atomic_write(path, "wb", inputs=inputs) as f:
        f.write(data)


# ---------------------------------------------------------------------------------------
# from a dense motion

def make_bone_keys(names, frames, positions, quaternions, interpolation=None) -> np.ndarray:
    """Build a bone key array.

    Parameters
    ----------
    names : sequence of str or bytes, length n
    frames : array of int, shape (n,)
    positions : array, shape (n, 3)
    quaternions : array, shape (n, 4) xyzw
    interpolation : array of uint8, shape (n, 64) or (64,), optional (default linear)
    """
    n = len(frames)
    keys = np.zeros(n, dtype=BONE_DTYPE)
    if isinstance(names, np.ndarray) and names.dtype.kind in "SV":
        raw = names.astype("S15")
    else:
        raw = np.array([nm if isinstance(nm, bytes) else encode_name(nm, 15, "bone name")
                        for nm in names], dtype="S15")
    keys["name"] = raw.view("V15") if n else keys["name"]
    keys["frame"] = np.asarray(frames, dtype=np.int64)
    keys["position"] = positions
    keys["quaternion"] = quaternions
    keys["interpolation"] = LINEAR_INTERPOLATION if interpolation is None else interpolation
    return keys


def motion_to_vmd(motion, model_name: str | None = None, bones=None, keep=None) -> VmdMotion:
    """A VMD with one linear key per frame and bone of a dense :class:`~gpchoreo.body.motion.Motion`.

    Parameters
    ----------
    motion : Motion
    model_name : str, optional
        Written into the header (cp932, cut on a character boundary to 20 bytes);
        default ``motion.model_name``.
    bones : sequence of str, optional
        The bones to write (default all of ``motion.bone_names``).
    keep : ndarray of bool, shape (n_frames,), optional
        The frames to key (default all).

    Returns
    -------
    VmdMotion
        "Vocaloid Motion Data 0002" header, keys sorted by frame then bone, the standard
        linear interpolation block, empty morph/camera/light/shadow/IK sections.
    """
    names = list(motion.bone_names) if bones is None else list(bones)
    idx = []
    for nm in names:
        i = motion.bone_index(nm)
        if i is None:
            raise ParameterError(f"motion has no bone {nm!r}")
        idx.append(i)
    raw = [encode_name(nm, 15, "bone name") for nm in names]
    # VMD frames are 30 fps; a motion at another rate is keyed at its own times, rounded.
    frames = np.rint(motion.times * 30.0).astype(np.int64)
    if frames.size and frames.min() < 0:
        raise ParameterError("motion starts before VMD frame 0")
    rows = slice(None) if keep is None else np.asarray(keep, dtype=bool)
    frames = frames[rows]
    n_f, n_b = len(frames), len(idx)
    pos = motion.positions[rows][:, idx].reshape(-1, 3)
    quat = motion.quaternions[rows][:, idx].reshape(-1, 4)
    keys = make_bone_keys(np.tile(np.array(raw, dtype="S15"), n_f),
                          np.repeat(frames, n_b), pos, quat)
    name = motion.model_name if model_name is None else model_name
    return VmdMotion(model_name_raw=encode_model_name(name), bone_keys=keys)


#: Bytes of the header's model name; MMD matches a motion to a model by it.
MODEL_NAME_BYTES = 20


def check_model_name(name: str, what: str = "--model-name") -> None:
    """Refuse a model name the header cannot hold whole: control characters, characters Shift-JIS has not,
    more than :data:`MODEL_NAME_BYTES` bytes (a cut name would no longer match the model's)."""
    if not name.isprintable():   # a newline or \x01 would go raw into the .vmd header
        raise ParameterError(f"{what} {name!r}: printable characters only (no control characters)")
    try:
        n_bytes = len(name.encode("cp932"))
    except UnicodeEncodeError:
        raise ParameterError(f"{what} {name!r}: VMD stores model names in Shift-JIS, and this one has "
                             f"characters Shift-JIS cannot hold") from None
    if n_bytes > MODEL_NAME_BYTES:
        raise ParameterError(f"{what} {name!r} is {n_bytes} bytes in Shift-JIS; VMD holds {MODEL_NAME_BYTES} "
                             f"(MMD matches a motion to a model by this name)")


def encode_model_name(name: str | None, what: str = "model name") -> bytes:
    """The header's 20-byte model name: printable characters only (a newline or ``\x01`` would go raw into
    the header and out through every tool that shows it), cut on a character boundary."""
    if name and not name.isprintable():
        raise ParameterError(f"{what} {name!r}: printable characters only (no control characters)")
    return encode_name(name or "", 20, what)


def make_camera_keys(frames, distance, target, rotation, fov, interpolation=None, perspective=0) -> np.ndarray:
    """Build a camera key array.

    Parameters
    ----------
    frames : array of int, shape (n,)
    distance : array, shape (n,)
        Signed distance from the target (MMD's default camera: -45).
    target : array, shape (n, 3)
        The point the camera looks at, MMD units.
    rotation : array, shape (n, 3)
        Euler angles x, y, z in radians.
    fov : array of int, shape (n,)
        Vertical field of view, whole degrees (MMD keeps an integer).
    interpolation : array of uint8, shape (n, 24) or (24,), optional
        Six curves (target X, Y, Z, rotation, distance, fov) x (x1, x2, y1, y2), each 0..127; default linear.
    perspective : int or array, shape (n,)
        MMD's perspective flag byte (0: perspective on).
    """
    n = len(frames)
    keys = np.zeros(n, dtype=CAMERA_DTYPE)
    keys["frame"] = np.asarray(frames, dtype=np.int64)
    keys["distance"] = distance
    keys["position"] = target
    keys["rotation"] = rotation
    keys["view_angle"] = np.asarray(fov, dtype=np.int64)
    keys["interpolation"] = LINEAR_CAMERA_INTERPOLATION if interpolation is None else interpolation
    keys["perspective"] = perspective
    return keys


def camera_vmd(keys: np.ndarray, name: str = "カメラ・照明") -> VmdMotion:
    """A camera motion: no bone or morph keys, the camera keys, empty light/shadow/IK sections.

    MMD names the model of a camera motion "カメラ・照明" (camera and light) and loads such a file onto the
    camera; the keys are written in frame order.
    """
    keys = np.asarray(keys, dtype=CAMERA_DTYPE)
    keys = keys[np.argsort(keys["frame"], kind="stable")]
    return VmdMotion(model_name_raw=encode_model_name(name), camera_keys=keys)
