"""What the benchmark scripts share: where the data and the caches are, and styles trained once and cached.

Not a script (the leading underscore): ``benchmarks/*.py`` and ``benchmarks/studies/*.py`` import it. The data
is the shared folder beside the repository (``../shared/data``, never copied in); caches go in the
git-ignored ``out/`` of the repository, so a clean checkout trains each style once and reuses it after.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
OUT = REPO / "out"  # git-ignored
WAVEFILE_SONG = DATA / "songs" / "wavefile_short.mp3"
WAVEFILE_BEATS = DATA / "reference_beats" / "songs__wavefile_short.beats"
WAVEFILE_START = 155  # corpus.toml: the motion frame at which WAVEFILE's song starts

TRACKERS = ("default", "dsp", "madmom", "net", "hybrid")


def tracker(kind: str, weights=None):
    """A beat tracker ``f(samples, sr, name="<audio>") -> BeatGrid`` by the benchmarks' ``--tracker`` name.

    ``default``: the DSP tracker with the shipped beat network, as ``gpchoreo beats`` (with ``weights``:
    those in its place); ``dsp``: the DSP
    tracker alone (``--tracker dsp``); ``madmom``: the optional extra; ``net`` / ``hybrid``: the beat network
    alone or in the older hybrid, with the exported ``weights`` (``.npz``).
    """
    from gpchoreo.music.tracking import track_beats

    if kind == "default":
        # the default tracker, with other weights in the shipped network's place when ``weights`` is given
        from gpchoreo.music.beat_net import load_net
        from gpchoreo.music.net_cues import default_net

        chosen_net = load_net(weights) if weights else default_net()
        return lambda y, sr, name="<audio>": track_beats(y, sr, name=name, net=chosen_net)
    if kind == "dsp":
        return lambda y, sr, name="<audio>": track_beats(y, sr, name=name)
    if kind == "madmom":
        from gpchoreo.music.madmom_tracker import track_beats_madmom

        return lambda y, sr, name="<audio>": track_beats_madmom(y, sr, name=name)
    if kind not in ("net", "hybrid"):
        raise SystemExit(f"unknown tracker {kind!r}: one of {', '.join(TRACKERS)}")
    if not weights:
        raise SystemExit(f"--tracker {kind} needs --weights W.npz")
    from gpchoreo.music.beat_net import load_net
    from gpchoreo.music.net_tracker import track_beats_hybrid, track_beats_net

    net = load_net(weights)
    chosen = track_beats_net if kind == "net" else track_beats_hybrid
    return lambda y, sr, name="<audio>": chosen(y, sr, net, name=name)


def manifest():
    """Every entry of ``../shared/data/corpus.toml``, in its order."""
    from gpchoreo.learn.corpus import load_manifest
    return load_manifest(DATA / "corpus.toml")

def cached_style(path: Path, entries, *, retrain: bool = False, mirror: bool = False, label: str = ""):
    """The style trained on ``entries``, cached at ``path`` (under ``OUT``) and loaded from there after.

    Parameters
    ----------
    path : Path
        The cache file (.npz); trained when missing or when ``retrain``.
    entries : list of CorpusEntry
        The dances to train on.
    retrain : bool
        Train again even if the cache exists.
    mirror : bool
        Also learn every bar's mirror image (``gpchoreo train --mirror``).
    label : str
        What the style is, for the one line on stderr after training.
    """
    from gpchoreo.learn.style import load_style, save_style
    from gpchoreo.learn.training import train_style

    if path.is_file() and not retrain:
        return load_style(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    style, report = train_style(entries, mirror=mirror)
    save_style(style, path)
    print(f"trained {label or path.name} in {time.perf_counter() - t0:.0f} s: {report.n_bars} bars, "
          f"{style.n_clusters} clusters", file=sys.stderr)
    return style
