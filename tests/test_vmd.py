"""VMD reading/writing: byte-exact round trips on every real file, headers, names, bad input."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from conftest import all_vmd_files
from gpchoreo.errors import InvalidFileError, ParameterError
from gpchoreo.io.vmd import (BONE_DTYPE, LINEAR_INTERPOLATION, SIGNATURE_V1, VmdMotion, decode_name,
                             encode_name, motion_to_vmd, read_vmd, read_vmd_bytes, vmd_to_bytes,
                             write_vmd)
from gpchoreo.body.motion import Motion

FILES = all_vmd_files()
WAVEFILE = [f for f in FILES if f.name == "wavefile_v2.vmd"][0]


@pytest.mark.parametrize("path", FILES, ids=[f.name for f in FILES])
def test_round_trip_byte_identical(path):
    data = path.read_bytes()
    vmd = read_vmd(path)
    assert vmd_to_bytes(vmd) == data
    assert len(vmd.bone_keys) > 0


def test_real_file_contents():
    vmd = read_vmd(WAVEFILE)
    assert vmd.version == "0002"
    assert vmd.model_name == "初音ミク"
    c = vmd.counts()
    assert c["bone keyframes"] == 14160 and c["morph keyframes"] == 1279
    assert c["show/IK keyframes"] is None          # this file ends after the shadow count
    assert "センター" in vmd.bone_names and "左足ＩＫ" in vmd.bone_names
    counts = vmd.bone_key_counts()
    assert sum(counts.values()) == 14160
    center = vmd.keys_for_bone("センター")
    assert len(center) == counts["センター"]
    assert vmd.n_frames == vmd.last_frame + 1 and vmd.duration == pytest.approx(vmd.last_frame / 30)


def test_write_vmd_atomic(tmp_path):
    vmd = read_vmd(WAVEFILE)
    out = tmp_path / "copy.vmd"
    write_vmd(vmd, out)
    assert out.read_bytes() == WAVEFILE.read_bytes()
    with pytest.raises(ParameterError):
        write_vmd(vmd, out, inputs=[out])


def test_names_cut_at_nul_and_junk_kept():
    raw = "センター".encode("cp932") + b"\0" + b"\xfd\xfd\xfd\xfd\xfd\xfd"
    assert len(raw) == 15
    keys = np.zeros(2, BONE_DTYPE)
    keys["name"] = np.array([raw, "センター".encode("cp932")], dtype="S15").view("V15")
    keys["quaternion"][:, 3] = 1
    keys["interpolation"] = LINEAR_INTERPOLATION
    vmd = VmdMotion(bone_keys=keys)
    data = vmd_to_bytes(vmd)
    back = read_vmd_bytes(data)
    assert back.bone_names == ["センター"]       # junk after NUL does not make a second bone
    assert vmd_to_bytes(back) == data
    assert bytes(back.bone_keys["name"][0]) == raw


def test_decode_name_truncated_multibyte():
    raw = "左足ＩＫ".encode("cp932")[:-1]           # a lead byte cut by the field width
    assert decode_name(raw) == "左足Ｉ"
    assert decode_name(b"\xff\xfe") != ""         # undecodable: replaced, never an exception


def test_encode_name_cuts_on_character_boundary():
    name = "あ" * 12                               # 24 bytes in cp932
    raw = encode_name(name, 20)
    assert len(raw) == 20 and decode_name(raw) == "あ" * 10
    raw = encode_name("a" + "あ" * 10, 20)         # 21 bytes: the last "あ" must not be split
    assert decode_name(raw) == "a" + "あ" * 9 and raw[19:] == b"\0"


def test_old_format_header():
    body = struct.pack("<I", 0)
    data = SIGNATURE_V1.ljust(30, b"\0") + b"model\0\0\0\0\0" + body
    vmd = read_vmd_bytes(data)
    assert vmd.version == "file" and vmd.model_name == "model" and vmd.n_sections == 1
    assert vmd_to_bytes(vmd) == data


def test_sections_absent_after_any_count():
    full = vmd_to_bytes(motion_to_vmd(Motion.rest(["センター"], 3)))
    header = 50
    for n_sections in range(1, 7):
        # cut the file after the n-th (empty except bones) section
        vmd = read_vmd_bytes(full)
        vmd.n_sections = n_sections
        data = vmd_to_bytes(vmd)
        back = read_vmd_bytes(data)
        assert back.n_sections == n_sections
        assert vmd_to_bytes(back) == data
    # cut right after the header, before the bone count: truncated, not an empty motion
    with pytest.raises(InvalidFileError, match=r"cut\.vmd.*byte 50.*ends after its header"):
        read_vmd_bytes(full[:header], "cut.vmd")


def test_show_ik_section_round_trip():
    vmd = motion_to_vmd(Motion.rest(["センター"], 2))
    from gpchoreo.io.vmd import ShowIkKey
    vmd.show_ik_keys = [ShowIkKey(0, 1, [(encode_name("左足ＩＫ", 20), 1), (encode_name("右足ＩＫ", 20), 0)]),
                        ShowIkKey(10, 0, [])]
    data = vmd_to_bytes(vmd)
    back = read_vmd_bytes(data)
    assert back.show_ik_keys[0].ik_states() == {"左足ＩＫ": True, "右足ＩＫ": False}
    assert back.show_ik_keys[1].frame == 10 and back.show_ik_keys[1].show == 0
    assert vmd_to_bytes(back) == data
    assert back.last_frame == 10


def test_motion_to_vmd_header_and_keys():
    m = Motion.rest(["センター", "上半身"], 4, model_name="初音ミク")
    m.positions[2, 0] = [1, 2, 3]
    vmd = motion_to_vmd(m)
    data = vmd_to_bytes(vmd)
    assert data[:30] == b"Vocaloid Motion Data 0002\0\0\0\0\0"
    assert data[30:50] == encode_name("初音ミク", 20)
    assert len(vmd.bone_keys) == 8
    assert vmd.bone_keys["frame"].tolist() == [0, 0, 1, 1, 2, 2, 3, 3]
    assert np.all(vmd.bone_keys["interpolation"] == LINEAR_INTERPOLATION)
    assert vmd.bone_keys["position"][4].tolist() == [1, 2, 3]
    assert motion_to_vmd(m, model_name="x" * 30).model_name == "x" * 20
    with pytest.raises(ParameterError):
        motion_to_vmd(m, bones=["nope"])


# --- bad input --------------------------------------------------------------------------

def _err(data):
    with pytest.raises(InvalidFileError) as ei:
        read_vmd_bytes(data, "bad.vmd")
    return ei.value


def test_empty_and_signature():
    e = _err(b"")
    assert e.section == "header" and "empty" in str(e) and "bad.vmd" in str(e)
    e = _err(b"Vocaloid Motion Data 0003" + b"\0" * 100)
    assert e.section == "header" and e.offset == 0


def test_truncated_header_and_count():
    data = WAVEFILE.read_bytes()
    e = _err(data[:40])
    assert e.section == "header"
    e = _err(data[:52])
    assert e.section == "bone keyframes" and e.offset == 50


def test_count_too_large_refused_before_allocating():
    data = bytearray(WAVEFILE.read_bytes())
    data[50:54] = struct.pack("<I", 0xFFFFFFFF)
    e = _err(bytes(data))
    assert e.section == "bone keyframes" and e.offset == 50 and "remain" in str(e)


def test_truncated_in_records():
    data = WAVEFILE.read_bytes()
    e = _err(data[:54 + 111 * 100 + 5])
    assert e.section == "bone keyframes"


def test_nan_position_named_with_offset():
    data = bytearray(WAVEFILE.read_bytes())
    off = 54 + 111 * 3 + 15 + 4 + 4          # record 3, position y
    data[off:off + 4] = struct.pack("<f", float("nan"))
    e = _err(bytes(data))
    assert e.section == "bone keyframes" and e.offset == off and "position" in str(e)
    data[off:off + 4] = struct.pack("<f", float("inf"))
    assert _err(bytes(data)).offset == off


def test_show_ik_count_too_large():
    vmd = motion_to_vmd(Motion.rest(["センター"], 1))
    data = bytearray(vmd_to_bytes(vmd))
    data[-4:] = struct.pack("<I", 10 ** 9)
    e = _err(bytes(data))
    assert e.section == "show/IK keyframes"


def test_missing_and_directory(tmp_path):
    with pytest.raises(InvalidFileError, match="no such file"):
        read_vmd(tmp_path / "nope.vmd")
    with pytest.raises(InvalidFileError, match="directory"):
        read_vmd(tmp_path)


# --- gpchoreo info ----------------------------------------------------------------------

def test_info_command(capsys, tmp_path):
    from gpchoreo.cli import main
    assert main(["info", str(WAVEFILE)]) == 0
    out = capsys.readouterr().out
    assert "初音ミク" in out and "bone keyframes:        14160" in out and "センター (center): 393" in out
    assert "show/IK keyframes:     absent" in out and "93.63 s" in out
    bad = tmp_path / "cut.vmd"
    bad.write_bytes(WAVEFILE.read_bytes()[:100])
    for arg in [str(bad), str(tmp_path / "missing.vmd"), str(tmp_path), str(tmp_path / "x.txt")]:
        (tmp_path / "x.txt").write_text("x")
        assert main(["info", arg]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err
