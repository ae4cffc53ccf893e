"""PMX / PMD skeleton reader: real models, a hand-built PMX, and bad input."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from gpchoreo.errors import InvalidFileError
from gpchoreo.io.model import read_model
from gpchoreo.body.skeleton import load_skeleton
from gpchoreo.body.skeleton import FLAG_APPEND_ROTATE, FLAG_IK

from conftest import PMD  # the real models; fixtures miku / tsumi live in conftest


def test_pmd_bones(miku):
    sk = miku
    assert sk.n_bones == 140
    assert sk.model_name == "初音ミク"
    assert sk.names[0] == "センター" and sk.parents[0] == -1
    assert sk.english_names[0] == "center"
    assert sk.names[sk.parents[sk.index("上半身")]] == "センター"
    assert sk.names[sk.parents[sk.index("左ひざ")]] == "左足"
    np.testing.assert_allclose(sk.rest_positions[0], [0, 8, 0], atol=1e-6)
    # Legs hang below the hips, the head is above the neck.
    assert sk.rest_positions[sk.index("左足首"), 1] < sk.rest_positions[sk.index("左ひざ"), 1] \
        < sk.rest_positions[sk.index("左足"), 1]
    assert sk.rest_positions[sk.index("頭"), 1] > sk.rest_positions[sk.index("首"), 1]
    assert sk.rest_positions[sk.index("左腕"), 0] > 0 > sk.rest_positions[sk.index("右腕"), 0]
    # 回転影響下 bones: the eyes follow 両目.
    i = sk.index("左目")
    assert sk.flags[i] & FLAG_APPEND_ROTATE and sk.names[sk.append_parents[i]] == "両目"


def test_pmd_ik(miku):
    sk = miku
    chains = {sk.names[c.bone]: c for c in sk.ik_chains}
    assert set(chains) >= {"左足ＩＫ", "右足ＩＫ", "左つま先ＩＫ", "右つま先ＩＫ"}
    leg = chains["左足ＩＫ"]
    assert sk.names[leg.target] == "左足首"
    assert [sk.names[l.bone] for l in leg.links] == ["左ひざ", "左足"]
    knee = leg.links[0]
    # The knee is recognised by name and may only bend backwards about X.
    assert knee.limit_min[0] < knee.limit_max[0] < 0
    assert knee.limit_min[1:].tolist() == [0, 0] and knee.limit_max[1:].tolist() == [0, 0]
    assert leg.links[1].limit_min is None
    assert leg.iterations > 0 and 0 < leg.limit_angle < 10
    assert sk.flags[leg.bone] & FLAG_IK


def test_pmx_bones(tsumi):
    sk = tsumi
    assert sk.n_bones == 283
    assert sk.names[0] == "全ての親" and sk.parents[0] == -1
    assert sk.names[sk.parents[sk.index("グルーブ")]] == "センター"
    assert sk.english_names[sk.index("グルーブ")] == "groove"
    assert sk.layers.max() >= 1
    c = sk.index("左肩C")
    assert sk.names[sk.append_parents[c]] == "左肩P" and sk.append_rates[c] == pytest.approx(-1.0)
    # Parents (and append sources) come before their bones in deform order.
    order = sk.deform_order()
    rank = {b: k for k, b in enumerate(order)}
    assert sorted(order) == list(range(sk.n_bones))
    for b in range(sk.n_bones):
        if sk.parents[b] >= 0:
            assert rank[sk.parents[b]] < rank[b]
    chains = {sk.names[c.bone]: c for c in sk.ik_chains}
    leg = chains["右足ＩＫ"]
    assert [sk.names[l.bone] for l in leg.links] == ["右ひざ", "右足"]
    assert leg.links[0].limit_max[0] == pytest.approx(-np.radians(0.5), abs=1e-6)


# ----------------------------------------------------------------------------- hand-built PMX


def _text(s: str) -> bytes:
    b = s.encode("utf-8")
    return struct.pack("<i", len(b)) + b


def build_pmx(version=2.0, weight_types=(0, 1, 2, 3), n_uv=1) -> bytes:
    """A tiny UTF-8 PMX with 1-byte indices: 4 vertices of different weight types, 3 bones."""
    out = [b"PMX ", struct.pack("<f", version), bytes([8, 1, n_uv, 1, 1, 1, 1, 1, 1])]
    out += [_text("テスト"), _text("test"), _text("comment"), _text("")]
    out.append(struct.pack("<i", len(weight_types)))
    for wt in weight_types:
        out.append(b"\0" * (32 + 16 * n_uv) + bytes([wt]))
        out.append({0: b"\0", 1: b"\0\1" + b"\0" * 4, 2: b"\0" * 4 + b"\0" * 16,
                    3: b"\0\1" + b"\0" * 40, 4: b"\0" * 4 + b"\0" * 16}[wt])
        out.append(b"\0" * 4)
    out.append(struct.pack("<i", 3) + bytes([0, 1, 2]))       # faces
    out.append(struct.pack("<i", 1) + _text("tex.png"))        # textures
    out.append(struct.pack("<i", 1) + _text("mat") + _text("") + b"\0" * (16 + 12 + 4 + 12 + 1 + 16 + 4)
               + bytes([0, 0, 0, 1, 0]) + _text("") + struct.pack("<i", 3))
    bones = []
    # bone 0: root, tail offset
    bones.append(_text("センター") + _text("center") + struct.pack("<3f", 0, 8, 0)
                 + struct.pack("<b", -1) + struct.pack("<i", 0) + struct.pack("<H", 0x001E)
                 + struct.pack("<3f", 0, 1, 0))
    # bone 1: child with append rotation from 0 at rate 0.5, tail bone index
    bones.append(_text("子") + _text("child") + struct.pack("<3f", 0, 10, 0)
                 + struct.pack("<b", 0) + struct.pack("<i", 1) + struct.pack("<H", 0x011B)
                 + struct.pack("<b", 2) + struct.pack("<b", 0) + struct.pack("<f", 0.5))
    # bone 2: IK bone targeting 1 with one limited link (0)
    bones.append(_text("IK") + _text("ik") + struct.pack("<3f", 0, 12, 0)
                 + struct.pack("<b", -1) + struct.pack("<i", 0) + struct.pack("<H", 0x003F)
                 + struct.pack("<b", -1)
                 + struct.pack("<b", 1) + struct.pack("<i", 7) + struct.pack("<f", 0.25)
                 + struct.pack("<i", 1) + struct.pack("<b", 0) + bytes([1])
                 + struct.pack("<3f", -1, 0, 0) + struct.pack("<3f", -0.1, 0, 0))
    out.append(struct.pack("<i", len(bones)) + b"".join(bones))
    out.append(b"\0" * 16)  # morphs etc. are never read
    return b"".join(out)


def test_hand_built_pmx(tmp_path):
    p = tmp_path / "tiny.pmx"
    p.write_bytes(build_pmx())
    sk = read_model(p)
    assert sk.model_name == "テスト"
    assert sk.names == ["センター", "子", "IK"]
    assert sk.english_names == ["center", "child", "ik"]
    assert sk.parents.tolist() == [-1, 0, -1]
    np.testing.assert_allclose(sk.rest_positions[1], [0, 10, 0])
    assert sk.layers.tolist() == [0, 1, 0]
    assert sk.append_parents.tolist() == [-1, 0, -1] and sk.append_rates[1] == pytest.approx(0.5)
    (c,) = sk.ik_chains
    assert (c.bone, c.target, c.iterations) == (2, 1, 7) and c.limit_angle == pytest.approx(0.25)
    np.testing.assert_allclose(c.links[0].limit_min, [-1, 0, 0])
    np.testing.assert_allclose(c.links[0].limit_max, [-0.1, 0, 0], rtol=1e-6)
    # QDEF (type 4) only exists in PMX 2.1.
    p.write_bytes(build_pmx(version=2.1, weight_types=(4, 0)))
    assert read_model(p).n_bones == 3
    p.write_bytes(build_pmx(version=2.0, weight_types=(4, 0)))
    with pytest.raises(InvalidFileError, match="weight deform type 4"):
        read_model(p)


# ----------------------------------------------------------------------------- bad input


def test_missing_empty_directory_signature(tmp_path):
    with pytest.raises(InvalidFileError, match="no such file"):
        read_model(tmp_path / "nope.pmx")
    with pytest.raises(InvalidFileError, match="directory"):
        read_model(tmp_path)
    (tmp_path / "e.pmx").write_bytes(b"")
    with pytest.raises(InvalidFileError, match="empty"):
        read_model(tmp_path / "e.pmx")
    (tmp_path / "x.pmx").write_bytes(b"Vocaloid Motion Data 0002")
    with pytest.raises(InvalidFileError, match="signature") as ei:
        read_model(tmp_path / "x.pmx")
    assert ei.value.offset == 0 and "x.pmx" in str(ei.value)


def test_truncated_names_section_and_offset(tmp_path):
    data = PMD.read_bytes()
    p = tmp_path / "cut.pmd"
    p.write_bytes(data[:-len(data) // 3])
    # Cutting inside the bone list says so, with an offset inside the file.
    ok = data[:283 + 4]
    p.write_bytes(ok)
    with pytest.raises(InvalidFileError) as ei:
        read_model(p)
    assert ei.value.section == "vertices" and 0 < ei.value.offset <= len(ok)
    assert "only 0 bytes remain" in str(ei.value) or "needs" in str(ei.value)


def test_hostile_counts_refused_before_allocating(tmp_path):
    data = bytearray(build_pmx())
    # The vertex count follows the four texts.
    off = 4 + 4 + 9 + sum(4 + len(s.encode()) for s in ("テスト", "test", "comment", ""))
    data[off:off + 4] = struct.pack("<i", 2**31 - 1)
    p = tmp_path / "h.pmx"
    p.write_bytes(bytes(data))
    with pytest.raises(InvalidFileError, match="vertex count") as ei:
        read_model(p)
    assert ei.value.section == "vertices" and ei.value.offset == off
    data[off:off + 4] = struct.pack("<i", -5)
    p.write_bytes(bytes(data))
    with pytest.raises(InvalidFileError, match="negative"):
        read_model(p)


def test_nan_rest_position_and_bad_parent(tmp_path):
    good = build_pmx()
    pos = good.index(struct.pack("<3f", 0, 10, 0))
    bad = good[:pos] + struct.pack("<3f", 0, float("nan"), 0) + good[pos + 12:]
    p = tmp_path / "n.pmx"
    p.write_bytes(bad)
    with pytest.raises(InvalidFileError, match="not finite") as ei:
        read_model(p)
    assert ei.value.section == "bones"
    # Parent index of bone 1 (right after its position) pointing past the end.
    bad = good[:pos + 12] + struct.pack("<b", 9) + good[pos + 13:]
    p.write_bytes(bad)
    with pytest.raises(InvalidFileError, match="parent"):
        read_model(p)


def test_bad_encoding_and_undecodable_name(tmp_path):
    good = bytearray(build_pmx())
    bad = bytearray(good)
    bad[9] = 7  # text encoding byte
    p = tmp_path / "enc.pmx"
    p.write_bytes(bytes(bad))
    with pytest.raises(InvalidFileError, match="encoding"):
        read_model(p)
    i = bytes(good).index("センター".encode())
    bad = bytearray(good)
    bad[i] = 0xFF
    p.write_bytes(bytes(bad))
    with pytest.raises(InvalidFileError, match="not valid utf-8"):
        read_model(p)


def _pmd_ik_end(data: bytes) -> int:
    """Byte offset just after the IK list of a PMD (walking the fixed-size sections)."""
    off = 283
    for size in (38, 2, 70):
        (n,) = struct.unpack_from("<I", data, off)
        off += 4 + size * n
    (n,) = struct.unpack_from("<H", data, off)
    off += 2 + 39 * n
    (n_ik,) = struct.unpack_from("<H", data, off)
    off += 2
    for _ in range(n_ik):
        n_links = data[off + 4]
        off += 11 + 2 * n_links
    return off


def test_pmd_without_english_names(tmp_path, miku):
    data = PMD.read_bytes()
    end = _pmd_ik_end(data)
    p = tmp_path / "old.pmd"
    p.write_bytes(data[:end])  # an old PMD: nothing after the IK list
    sk = read_model(p)
    assert sk.names == miku.names and set(sk.english_names) == {""}
    assert len(sk.ik_chains) == len(miku.ik_chains)
    # Cutting inside the morphs that follow is an error naming the section.
    p.write_bytes(data[:end + 30])
    with pytest.raises(InvalidFileError) as ei:
        read_model(p)
    assert ei.value.section == "morphs"


def test_parent_cycle_refused(tmp_path):
    good = build_pmx()
    pos = good.index(struct.pack("<3f", 0, 8, 0))
    bad = good[:pos + 12] + struct.pack("<b", 1) + good[pos + 13:]  # 0 -> 1 -> 0
    p = tmp_path / "cycle.pmx"
    p.write_bytes(bad)
    bones = read_model(p)  # the file reader returns the records as they are ...
    assert list(bones.parents[:2]) == [1, 0]
    with pytest.raises(InvalidFileError, match="cycle.pmx.*cycle"):
        load_skeleton(p)  # ... and building a skeleton from them refuses the cycle
