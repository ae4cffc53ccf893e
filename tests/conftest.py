"""Shared fixtures: the real data lives in ../shared/data beside the repository (never copied in)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATA = (REPO.parent / "shared" / "data").resolve()


@pytest.fixture(scope="session", autouse=True)
def _private_cache_folder(tmp_path_factory):
    """Training caches per-motion results in the user's cache folder: tests get their own."""
    import os
    old = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("xdg-cache"))
    yield
    if old is None:
        os.environ.pop("XDG_CACHE_HOME", None)
    else:
        os.environ["XDG_CACHE_HOME"] = old


@pytest.fixture(scope="session", autouse=True)
def _ctrl_c_as_in_a_terminal():
    """Ctrl-C reaches the tests and the commands they start, even when the suite itself was started in the
    background (`pytest &` in a script): a shell starts such a job with SIGINT ignored, every child inherits
    that, and the tests of what Ctrl-C does would then wait for a signal that never arrives."""
    import signal
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    if previous is signal.SIG_IGN:
        signal.signal(signal.SIGINT, previous)


def _corpus():
    with open(DATA / "corpus.toml", "rb") as f:
        return tomllib.load(f)


def require_data() -> Path:
    """The real data folder, or the one clear failure (also when called at collection, by a module)."""
    if not DATA.is_dir():
        pytest.fail(f"real data not found at {DATA}: CI must place shared/ beside the repository", pytrace=False)
    return DATA


@pytest.fixture(scope="session")
def data_dir() -> Path:
    return require_data()


@pytest.fixture(scope="session")
def corpus() -> dict:
    return _corpus()


def all_vmd_files() -> list[Path]:
    """Every real .vmd under ../shared/data (dances and non-dances), sorted."""
    return sorted(require_data().rglob("*.vmd"))


#: The real models: the MMD-bundled PMD (standard bones) and a PMX 2.0 with the full standard set.
PMD = DATA / "models" / "miku_v2" / "miku_v2.pmd"
PMX = DATA / "models" / "tsumi_miku_v4" / "tsumi_miku_v4.pmx"


@pytest.fixture(scope="session")
def miku():
    from gpchoreo.body.skeleton import load_skeleton
    return load_skeleton(PMD)


@pytest.fixture(scope="session")
def tsumi():
    from gpchoreo.body.skeleton import load_skeleton
    return load_skeleton(PMX)


@pytest.fixture(scope="session")
def click_song(tmp_path_factory) -> Path:
    """A 6-s click track at 120 BPM (a 30-ms 880 Hz tone every 0.5 s), 22050 Hz mono WAV."""
    import numpy as np
    import soundfile as sf

    path = tmp_path_factory.mktemp("clicks") / "song.wav"
    sr = 22050
    t = np.arange(sr * 6) / sr
    sf.write(path, (np.sin(2 * np.pi * 880 * t) * (np.mod(t, 0.5) < 0.03)).astype(np.float32), sr)
    return path
