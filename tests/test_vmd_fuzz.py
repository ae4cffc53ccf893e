"""Fuzzing the VMD reader: truncated and mutated real files raise only InvalidFileError."""

from __future__ import annotations

import struct

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import all_vmd_files
from gpchoreo.errors import InvalidFileError
from gpchoreo.io.vmd import motion_to_vmd, read_vmd_bytes, vmd_to_bytes, ShowIkKey, encode_name
from gpchoreo.body.motion import Motion

# small real files (fast) plus one with every section present, incl. show/IK keys
_SMALL = [f.read_bytes() for f in all_vmd_files() if f.stat().st_size < 80_000][:4]
_v = motion_to_vmd(Motion.rest(["センター", "左足ＩＫ"], 3))
_v.show_ik_keys = [ShowIkKey(0, 1, [(encode_name("左足ＩＫ", 20), 1)]), ShowIkKey(5, 1, [])]
SAMPLES = _SMALL + [vmd_to_bytes(_v)]


def _read(data):
    try:
        vmd = read_vmd_bytes(data, "fuzz.vmd")
    except InvalidFileError as exc:
        assert "fuzz.vmd" in str(exc)
        return None
    # anything that parses writes back to the very same bytes
    assert vmd_to_bytes(vmd) == data
    return vmd


SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=list(HealthCheck))


@SETTINGS
@given(st.sampled_from(range(len(SAMPLES))), st.floats(0, 1))
def test_truncated(i, frac):
    data = SAMPLES[i]
    _read(data[:int(len(data) * frac)])


@SETTINGS
@given(st.sampled_from(range(len(SAMPLES))), st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)),
                                                        min_size=1, max_size=8))
def test_mutated_bytes(i, edits):
    data = bytearray(SAMPLES[i])
    for frac, val in edits:
        data[min(int(frac * len(data)), len(data) - 1)] = val
    _read(bytes(data))


def _count_offsets(data):
    """Byte offsets of every section count in a well-formed file."""
    vmd = read_vmd_bytes(data)
    pos = 50
    offs = []
    for attr, size in (("bone_keys", 111), ("morph_keys", 23), ("camera_keys", 61), ("light_keys", 28),
                       ("shadow_keys", 9))[:vmd.n_sections]:
        offs.append(pos)
        pos += 4 + size * len(getattr(vmd, attr))
    if vmd.n_sections == 6:
        offs.append(pos)
    return offs


@SETTINGS
@given(st.sampled_from(range(len(SAMPLES))), st.integers(0, 5), st.integers(0, 2 ** 32 - 1))
def test_mutated_counts(i, which, count):
    data = bytearray(SAMPLES[i])
    offs = _count_offsets(bytes(data))
    off = offs[which % len(offs)]
    data[off:off + 4] = struct.pack("<I", count)
    _read(bytes(data))


@SETTINGS
@given(st.binary(max_size=200))
def test_random_bytes_after_signature(tail):
    _read(b"Vocaloid Motion Data 0002\0\0\0\0\0" + tail)
    _read(tail)
