"""Property-based fuzzing of the PMX / PMD readers: truncated and mutated real models.

Whatever the bytes, the reader returns a Skeleton or raises InvalidFileError -- never
another exception. Mutations are aimed at the part the reader interprets (header and the
bone / IK sections) as well as anywhere in the file.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import DATA
from gpchoreo.errors import InvalidFileError
from gpchoreo.body.skeleton import skeleton_from_bytes
from gpchoreo.body.motion import Motion
from gpchoreo.body.kinematics import forward_kinematics
from gpchoreo.body.skeleton import Skeleton

FILES = {
    "pmd": DATA / "models" / "miku_v2" / "miku_v2.pmd",
    "pmx": DATA / "models" / "tsumi_miku_v4" / "tsumi_miku_v4.pmx",
}
_CACHE = {}


def _model(kind):
    """(bytes, start of the bone section, end of what the reader reads) of a real model."""
    if kind not in _CACHE:
        data = FILES[kind].read_bytes()

        def section_at(n):
            try:
                skeleton_from_bytes(data[:n])
            except InvalidFileError as e:
                return e.section
            return None

        # Binary searches over truncation length: where "bones" starts, and (PMX) the
        # shortest prefix the reader accepts. A PMD's English bone names come after the
        # morphs, so for PMD everything to the end of the file counts.
        order = ["header", "model info", "vertices", "faces", "textures", "materials"]
        lo, hi = 0, len(data)
        while lo < hi:
            mid = (lo + hi) // 2
            if section_at(mid) in order:
                lo = mid + 1
            else:
                hi = mid
        bones = lo
        end = len(data)
        if kind == "pmx":
            # The PMX reader stops after the bones: longer prefixes all succeed.
            lo, hi = bones, len(data)
            while lo < hi:
                mid = (lo + hi) // 2
                if section_at(mid) is None:
                    hi = mid
                else:
                    lo = mid + 1
            end = lo
        _CACHE[kind] = (data, bones, end)
    return _CACHE[kind]


def _check(data):
    try:
        sk = skeleton_from_bytes(data, "fuzz.model")
    except InvalidFileError as e:
        assert str(e).startswith("fuzz.model")
        return
    assert isinstance(sk, Skeleton)
    assert len(sk.names) == len(sk.parents) == sk.rest_positions.shape[0]
    assert all(-1 <= p < sk.n_bones for p in sk.parents)
    for c in sk.ik_chains:
        assert 0 <= c.bone < sk.n_bones and 0 <= c.target < sk.n_bones
    # A model that parses must also pose: FK (with IK) on a short motion does not raise.
    m = Motion.rest(["センター", "左足ＩＫ"], 2)
    m.positions[:, 1] = [0.5, 1.0, -0.5]
    with np.errstate(all="ignore"):
        wp, wr = forward_kinematics(m, sk)
    assert wp.shape == (2, sk.n_bones, 3)


FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow],
                derandomize=True)


@pytest.mark.parametrize("kind", ["pmd", "pmx"])
@FUZZ
@given(frac=st.floats(0.0, 1.0), near=st.booleans())
def test_truncated(kind, frac, near):
    data, bones, end = _model(kind)
    n = int(bones + frac * (end - bones)) if near else int(frac * len(data))
    _check(data[:n])


@pytest.mark.parametrize("kind", ["pmd", "pmx"])
@FUZZ
@given(where=st.floats(0.0, 1.0), region=st.sampled_from(["header", "bones", "any"]),
       how=st.sampled_from(["byte", "int32", "ff", "float"]), value=st.integers(0, 2**32 - 1))
def test_mutated(kind, where, region, how, value):
    data, bones, end = _model(kind)
    lo, hi = {"header": (0, 300), "bones": (bones, end), "any": (0, len(data))}[region]
    off = min(int(lo + where * (hi - lo)), len(data) - 4)
    b = bytearray(data)
    if how == "byte":
        b[off] = value & 0xFF
    elif how == "int32":
        b[off:off + 4] = struct.pack("<I", value)
    elif how == "ff":
        b[off:off + 4] = b"\xff\xff\xff\xff"
    else:
        b[off:off + 4] = struct.pack("<f", [float("nan"), float("inf"), -1e30, 1e30][value % 4])
    _check(bytes(b))


def test_section_search_found_bones():
    for kind in FILES:
        data, bones, end = _model(kind)
        assert 0 < bones < end <= len(data)
