"""VMD I/O figures: keyframes parsed per second (gpchoreo vs an independent pure-Python reader)
and the time to sample every real dance to a dense 30 fps Motion.

Makes: README, Figures: the rows "VMD reading, keyframes/s, gpchoreo vs mmd-bone-tools" and "sample all 33 real .vmd to 30 fps".

::

    python benchmarks/io.py

The independent reader is ``mmd-bone-tools`` (PyPI, pure Python, one object per record). When it
is not installed, a plain ``struct.unpack``-per-record reader written here stands in, labelled so.
Ratios are within one run on the same machine.
"""

from __future__ import annotations

import argparse
import struct
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DATA, REPO  # noqa: E402


def struct_reader(data: bytes) -> int:
    """Baseline: bone and morph records decoded one by one with struct (names decoded too)."""
    pos = 50
    n = struct.unpack_from("<I", data, pos)[0]
    pos += 4
    keys = []
    rec = struct.Struct("<15sI3f4f64s")
    for _ in range(n):
        name, frame, *vals = rec.unpack_from(data, pos)
        keys.append((name.split(b"\0")[0].decode("cp932", "replace"), frame, vals))
        pos += rec.size
    m = struct.unpack_from("<I", data, pos)[0] if pos + 4 <= len(data) else 0
    pos += 4
    mrec = struct.Struct("<15sIf")
    for _ in range(m):
        name, frame, w = mrec.unpack_from(data, pos)
        keys.append((name.split(b"\0")[0].decode("cp932", "replace"), frame, w))
        pos += mrec.size
    return len(keys)

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="best of N timings (default 3)")
    args = ap.parse_args(argv)

    sys.path.insert(0, str(REPO / "src"))
    from gpchoreo.io.vmd import read_vmd_bytes
    from gpchoreo.body.motion import sample_vmd

    files = sorted(DATA.rglob("*.vmd"))
    blobs = [f.read_bytes() for f in files]
    try:
        from mmd_bone_tools.vmd import read_vmd as other_read

        def other(data):
            m = other_read(data)
            return len(m.bones) + len(m.morphs)
        other_name = "mmd-bone-tools (PyPI, pure Python)"
    except ImportError:
        other, other_name = struct_reader, "struct.unpack per record (stand-in: mmd-bone-tools not installed)"

    n_keys = sum(len(v.bone_keys) + len(v.morph_keys) for v in (read_vmd_bytes(b) for b in blobs))

    def best(fn):
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return min(times)

    t_ours = best(lambda: [read_vmd_bytes(b) for b in blobs])
    t_other = best(lambda: [other(b) for b in blobs])
    counted = sum(other(b) for b in blobs)
    assert counted == n_keys, (counted, n_keys)

    vmds = [read_vmd_bytes(b) for b in blobs]
    t_sample = best(lambda: [sample_vmd(v) for v in vmds])
    n_samples = sum(m.n_frames * m.n_bones for m in (sample_vmd(v) for v in vmds))
    t_load = best(lambda: [sample_vmd(read_vmd_bytes(b)) for b in blobs])

    print(f"files: {len(files)} real .vmd under {DATA}, {n_keys} bone+morph keyframes, "
          f"{sum(map(len, blobs)) / 1e6:.1f} MB")
    print(f"gpchoreo read_vmd:      {t_ours:8.3f} s  {n_keys / t_ours / 1e6:8.2f} M keyframes/s")
    print(f"{other_name}:")
    print(f"                        {t_other:8.3f} s  {n_keys / t_other / 1e6:8.2f} M keyframes/s")
    print(f"speed ratio:            {t_other / t_ours:8.1f} x  (target >= 10 x)")
    print(f"sample all to 30 fps:   {t_sample:8.3f} s  ({n_samples / 1e6:.1f} M bone-frames, "
          f"{n_samples / t_sample / 1e6:.1f} M bone-frames/s)")
    print(f"read + sample all:      {t_load:8.3f} s")
    return 0

if __name__ == "__main__":
    sys.exit(main())
