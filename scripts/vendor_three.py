"""Rebuild the vendored three.js files of the web viewer from the npm package, and check their hashes.

The viewer (``gpchoreo view``, ``gpchoreo preview --look model``) runs three.js r171 in the browser: the last
release that still ships the MMD addons (MMDLoader, MMDAnimationHelper, MMDPhysics; r172 removed them). The files
live as package data under ``src/gpchoreo/show/web/vendor/three/``, laid out as in the npm package so that the
addons' relative imports (``../libs/mmdparser.module.js``) resolve unchanged.

Usage::

    python scripts/vendor_three.py            # npm pack three@0.171.0, copy the files, check them against SHA256SUMS
    python scripts/vendor_three.py --check    # only check the committed files against SHA256SUMS (no network)

``SHA256SUMS`` beside the files is committed. A rebuild whose bytes differ from it fails and writes nothing.
"""

from __future__ import annotations

import argparse
import hashlib
import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

VERSION = "0.171.0"
VENDOR = Path(__file__).resolve().parents[1] / "src" / "gpchoreo" / "show" / "web" / "vendor"
SUMS = VENDOR / "SHA256SUMS"
# Paths inside the npm package (under package/). The page's import map points the bare specifier "three" at
# build/three.module.min.js, which imports ./three.core.min.js.
FILES = (
    "LICENSE",
    "build/three.module.min.js",
    "build/three.core.min.js",
    "examples/jsm/loaders/MMDLoader.js",
    "examples/jsm/loaders/TGALoader.js",
    "examples/jsm/shaders/MMDToonShader.js",
    "examples/jsm/libs/mmdparser.module.js",
    "examples/jsm/animation/MMDAnimationHelper.js",
    "examples/jsm/animation/CCDIKSolver.js",
    "examples/jsm/animation/MMDPhysics.js",
    "examples/jsm/libs/ammo.wasm.js",
    "examples/jsm/libs/ammo.wasm.wasm",
    "examples/jsm/controls/OrbitControls.js",
    "examples/jsm/effects/OutlineEffect.js",
)


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_sums() -> dict[str, str]:
    """``{relative path under vendor/: hex digest}`` from the committed SHA256SUMS."""
    sums = {}
    for line in SUMS.read_text(encoding="utf-8").splitlines():
        if line.strip():
            digest, name = line.split(maxsplit=1)
            sums[name] = digest
    return sums


def check(root: Path) -> list[str]:
    """Names under ``root`` whose bytes do not match SHA256SUMS (or are missing)."""
    bad = []
    for name, digest in read_sums().items():
        p = root / name
        if not p.is_file() or sha256(p) != digest:
            bad.append(name)
    return bad


def rebuild() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        subprocess.run(["npm", "pack", f"three@{VERSION}", "--silent"], cwd=tmp, check=True,
                       stdout=subprocess.DEVNULL)
        (tgz,) = tmp.glob("three-*.tgz")
        with tarfile.open(tgz) as tar:
            for name in FILES:
                member = tar.getmember(f"package/{name}")
                if not member.isfile():
                    raise SystemExit(f"{tgz.name}: package/{name} is not a regular file")
                tar.extract(member, tmp / "x", filter="data")
        staged = tmp / "staged" / "three"
        for name in FILES:
            dst = staged / name
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(tmp / "x" / "package" / name, dst)
        if SUMS.exists():
            bad = check(staged.parent)
            if bad:
                print("hash mismatch, nothing written: " + ", ".join(bad), file=sys.stderr)
                return 1
        else:  # first vendoring: record the hashes
            lines = [f"{sha256(staged / n)}  three/{n}" for n in FILES]
            SUMS.write_text("\n".join(lines) + "\n", encoding="utf-8")
        target = VENDOR / "three"
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(staged, target)
    print(f"three@{VERSION}: {len(FILES)} files in {target}, hashes match {SUMS.name}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check the committed files (no npm)")
    args = ap.parse_args(argv)
    if args.check:
        bad = check(VENDOR)
        if bad:
            print("hash mismatch: " + ", ".join(bad), file=sys.stderr)
            return 1
        print(f"{len(read_sums())} vendored files match {SUMS.name}")
        return 0
    return rebuild()


if __name__ == "__main__":
    sys.exit(main())
