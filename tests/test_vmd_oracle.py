"""Cross-check the VMD reader against an independent one: the npm package mmd-parser (test-only)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import all_vmd_files
from gpchoreo.io.vmd import decode_name, motion_to_vmd, read_vmd, write_vmd
from gpchoreo.body.motion import load_motion

ORACLE = Path(__file__).parent / "oracle"
NODE = shutil.which("node")

needs_node = pytest.mark.skipif(
    NODE is None or not (ORACLE / "node_modules" / "mmd-parser").is_dir(),
    reason="node or tests/oracle/node_modules missing (run: cd tests/oracle && npm install)")


def oracle(path) -> dict:
    out = subprocess.run([NODE, str(ORACLE / "vmd_json.js"), str(path)], capture_output=True,
                         check=True, timeout=60)
    return json.loads(out.stdout)


def compare(path):
    ref = oracle(path)
    vmd = read_vmd(path)
    assert ref["magic"] == "Vocaloid Motion Data 0002"
    assert ref["name"] == vmd.model_name
    assert ref["motionCount"] == len(vmd.bone_keys)
    assert ref["morphCount"] == len(vmd.morph_keys)
    assert ref["cameraCount"] == len(vmd.camera_keys)
    for which, rec in (("firstMotion", vmd.bone_keys[0]), ("lastMotion", vmd.bone_keys[-1])):
        r = ref[which]
        assert r["name"] == decode_name(bytes(rec["name"]))
        assert r["frame"] == int(rec["frame"])
        np.testing.assert_array_equal(np.float32(r["position"]), rec["position"])
        np.testing.assert_array_equal(np.float32(r["rotation"]), rec["quaternion"])
        assert r["interpolation"] == rec["interpolation"].tolist()
    if len(vmd.morph_keys):
        r = ref["lastMorph"]
        assert r["name"] == decode_name(bytes(vmd.morph_keys[-1]["name"]))
        assert np.float32(r["weight"]) == vmd.morph_keys[-1]["weight"]
    # every record: frame numbers and float sums agree
    assert ref["frameSum"] == int(vmd.bone_keys["frame"].astype(np.int64).sum())
    assert ref["posSum"] == pytest.approx(float(vmd.bone_keys["position"].astype(np.float64).sum()), abs=1e-3)
    assert ref["rotSum"] == pytest.approx(float(vmd.bone_keys["quaternion"].astype(np.float64).sum()), abs=1e-3)
    return ref


FILES = [f for f in all_vmd_files() if f.name in
         {"wavefile_v2.vmd", "GFRIEND_Rough.vmd", "02_dance_loop.vmd", "motion_small.vmd", "walk.vmd"}]


@needs_node
@pytest.mark.parametrize("path", FILES, ids=[f.name for f in FILES])
def test_real_files_match_oracle(path):
    compare(path)


@needs_node
def test_written_motion_loads_in_oracle(tmp_path):
    m = load_motion([f for f in FILES if f.name == "wavefile_v2.vmd"][0]).frames(0, 90)
    m.model_name = "初音ミク"
    out = tmp_path / "written.vmd"
    write_vmd(motion_to_vmd(m), out)
    ref = compare(out)
    assert ref["motionCount"] == 90 * m.n_bones and ref["name"] == "初音ミク"
    assert ref["lastMotion"]["frame"] == 89
    assert ref["lastMotion"]["interpolation"][:16] == [20] * 8 + [107] * 8


def test_every_record_matches_mmd_bone_tools():
    """A second independent reader (PyPI mmd-bone-tools, pure Python): every bone and morph record."""
    mbt = pytest.importorskip("mmd_bone_tools.vmd")
    for path in FILES:
        ref = mbt.read_vmd(path.read_bytes())
        vmd = read_vmd(path)
        assert ref.model_name == vmd.model_name
        assert [b.frame for b in ref.bones] == vmd.bone_keys["frame"].tolist()
        np.testing.assert_array_equal(np.float32([b.position for b in ref.bones]), vmd.bone_keys["position"])
        np.testing.assert_array_equal(np.float32([b.rotation for b in ref.bones]), vmd.bone_keys["quaternion"])
        assert [b.raw_name for b in ref.bones] == [bytes(n) for n in vmd.bone_keys["name"]]
        assert [m.frame for m in ref.morphs] == vmd.morph_keys["frame"].tolist()
        assert ref.bone_names() == vmd.bone_names
