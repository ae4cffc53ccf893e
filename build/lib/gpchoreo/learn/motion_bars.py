"""One training motion's share of the work: its grid, its bars and their bar GPs, as plain arrays.

Every bar's GP depends on that bar only (``benchmarks/train.py`` checks that fitting each motion's
bars apart gives the same bytes as fitting the corpus at once), so a motion is a self-contained
task: it can run in another process or on a Dask worker, and its result can be cached
(:mod:`gpchoreo.learn.cache`). What comes back is small: a bar model's curve on the canonical
phases, its travel per bar, its hyperparameters.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import GpchoreoError
from .compute import code_fingerprint
from .corpus import CorpusEntry


@dataclass(frozen=True)
class MotionBars:
    """The bar models of one motion.

    Attributes
    ----------
    curves : ndarray, shape (n_bars, n_phases, d)
        Each bar model's posterior mean on ``arange(n_phases) / n_phases``, drift removed.
    change : ndarray, shape (n_bars, d)
        Pose change from each bar's downbeat to the next (:attr:`gpchoreo.learn.bars.Bar.change`).
    lam, noise_var : ndarray, shape (n_bars,)
        Fitted GP hyperparameters.
    index : ndarray of int, shape (n_bars,)
        Bar numbers in the motion's grid.
    n_still : int
        Bars dropped as not moving when the motion was cut.
    tempo : float
        BPM of the motion's grid.
    grid_source : str
        Where the grid came from ("motion", "audio", ...).
    warning : str
        A song offset the dance contradicts (empty when none).
    stage : dict
        How the dance used the stage (:func:`dance_stage_figures`).
    face : dict or None
        Its face numbers (:func:`gpchoreo.learn.face_stats.dance_face`), None without a face.
    """

    curves: np.ndarray
    change: np.ndarray
    lam: np.ndarray
    noise_var: np.ndarray
    index: np.ndarray
    n_still: int
    tempo: float
    grid_source: str
    warning: str = ""
    stage: dict = field(default_factory=dict)
    face: dict | None = None


@dataclass(frozen=True)
class LeftOut:
    """A motion that gives no bars, and why (one line that names the file); its face still counts."""

    reason: str
    face: dict | None = None


def dance_stage_figures(motion, world=None) -> dict:
    """How a training dance used the stage (:func:`gpchoreo.body.stage.motion_stage_measures` on the standard
    skeleton, rounded), stored with its source so a new dance can be set beside its style's dancers; empty
    for a motion too short or without the bones.

    ``world``: ``forward_kinematics(motion, standard_skeleton())`` when computed already, with or without the
    leg IK (the figures read the hips and the head, which hang above it: the same bits either way).
    """
    from ..body.skeleton import standard_skeleton
    from ..body.stage import SKIP_SECONDS, motion_stage_measures, stage_measures
    from ..errors import GpchoreoError

    try:
        if world is not None:
            figures = stage_measures(*world, standard_skeleton().names, motion.fps, SKIP_SECONDS)
        else:
            figures = motion_stage_measures(motion, ik=False)   # the hips and the head hang above the leg IK
    except GpchoreoError:
        return {}
    return {k: round(float(v), 4) for k, v in figures.items()} | {"seconds": round(float(motion.duration), 2)}


def training_bones(vmd, encoder) -> list:
    """The bones of ``vmd`` that training reads, in the VMD's order.

    The grid reads the standard skeleton's bones (forward kinematics), the encoder its table and
    the bones it folds away; fingers, eyes and props are never read, so they are not sampled.
    Bones the VMD lacks stay absent (not added at rest), so every array read is the one a full
    sampling gives.
    """
    from ..body.pose import FOLDED_BONES
    from ..body.skeleton import standard_skeleton
    from ..io.vmd import decode_name

    wanted = set(standard_skeleton().names) | set(encoder.bone_names_) | set(FOLDED_BONES)
    names = vmd.bone_name_keys()
    uniq, first = np.unique(names, return_index=True)
    ordered = [decode_name(uniq[i]) for i in np.argsort(first)]
    return [b for b in dict.fromkeys(ordered) if b in wanted]


def motion_bars(entry: CorpusEntry, encoder_config: dict, n_phases: int, song=None,
                data: bytes | None = None) -> MotionBars | LeftOut:
    """Grid, bars and bar GPs of one corpus entry.

    Parameters
    ----------
    entry : CorpusEntry
    encoder_config : dict
        :meth:`PoseEncoder.get_config` of the encoder (plain data, so the task travels).
    n_phases : int
        Canonical phases per bar.
    song : BeatGrid, optional
        The entry's song grid in audio time, when it has a song and it was tracked already.
    data : bytes, optional
        The .vmd's bytes (a worker on another machine need not see the file); default: read it.

    Returns
    -------
    MotionBars, or LeftOut when the motion is unusable (a bad file, no steady beat, no full bar).
    """
    from ..body.kinematics import forward_kinematics
    from ..body.motion import sample_vmd
    from ..body.pose import PoseEncoder
    from ..body.skeleton import standard_skeleton
    from ..io.vmd import read_vmd, read_vmd_bytes
    from .bars import segment_bars
    from .face_stats import dance_face
    from .gp import BarGP
    from .grids import check_song_offset, grid_for_entry

    encoder = PoseEncoder.from_config(encoder_config)
    try:
        vmd = read_vmd_bytes(data, entry.motion) if data is not None else read_vmd(entry.motion)
    except GpchoreoError as exc:
        return LeftOut(str(exc))
    try:
        motion = sample_vmd(vmd, bones=training_bones(vmd, encoder))
    except GpchoreoError as exc:
        return LeftOut(str(exc), dance_face(vmd))
    face = dance_face(vmd, motion)    # a dance left out for its grid still shows the style its face
    try:
        # one forward kinematics for the grid (or the song-offset check) and the stage figures; a grid
        # of a fixed bpm and offset reads none, and the stage figures alone take the cheaper one without IK
        fixed = entry.beats is None and entry.audio is None and entry.bpm is not None and entry.offset is not None
        world = None if fixed else forward_kinematics(motion, standard_skeleton())
        pos = None if world is None else world[0]
        grid, src = grid_for_entry(entry, motion, song=song, world_positions=pos)
        poses = encoder.transform(motion)  # folds 全ての親/グルーブ into センター/足ＩＫ
        bars, n_still = segment_bars(poses, motion.fps, grid, encoder.bar_normalise)
    except GpchoreoError as exc:
        return LeftOut(str(exc), face)
    if not bars:
        return LeftOut("no full bar with movement on its beat grid", face)
    warning = ""
    if src in ("audio", "beats file"):
        warning = check_song_offset(entry, motion, grid, world_positions=pos) or ""
    # the drift per cycle is removed before the GP (see train_style), added back when rendered
    periodic = [b.poses - (b.phases - 0.5)[:, None] * b.change[None, :] for b in bars]
    gp = BarGP().fit([b.phases for b in bars], periodic)
    curves = np.asarray(gp.predict(np.arange(n_phases) / n_phases))
    return MotionBars(curves=curves, change=np.stack([b.change for b in bars]),
                      lam=np.asarray(gp.lam_, dtype=np.float64), noise_var=np.asarray(gp.noise_var_, dtype=np.float64),
                      index=np.array([b.index for b in bars], dtype=np.int64), n_still=int(n_still),
                      tempo=float(grid.tempo), grid_source=src, warning=warning,
                      stage=dance_stage_figures(motion, world), face=face)


def song_grid(audio) -> "BeatGrid":  # noqa: F821 (imported lazily)
    """The tracked beat grid of a song file (audio time), for the motions that dance to it."""
    from .grids import _song_grid
    return _song_grid(str(audio))


def song_grid_task(name: str, data: bytes | None = None):
    """A song's beat grid (audio time): from the file ``name``, or from its bytes ``data`` on a worker."""
    import tempfile

    from ..io.audio import load_audio
    from ..music.tracking import track_beats
    try:
        if data is None:
            return song_grid(name)
        with tempfile.TemporaryDirectory(prefix="gpchoreo-song-") as tmp:
            p = Path(tmp) / Path(name).name
            p.write_bytes(data)
            samples, sr = load_audio(p)
        return track_beats(samples, sr, name=name)
    except GpchoreoError as exc:   # its motions are left out with this reason
        return LeftOut(str(exc))


# ---------------------------------------------------------------------------------------------
# Cache keys: a result is reused only for the same bytes in, the same options and the same code

#: Kinds of cache entries (folders in the cache).
MOTION_KIND, SONG_KIND = "motion-bars", "song-grid"


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, ensure_ascii=False).encode()).hexdigest()


def _file_digest(path) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def motion_key(entry: CorpusEntry, motion_digest: str, encoder_config: dict, n_phases: int,
               song_digest: str | None) -> str:
    """Cache key of one entry's bar models: its bytes, its grid's sources and options, the encoder."""
    grid = {"audio_start_frame": entry.audio_start_frame, "bpm": entry.bpm, "offset": entry.offset,
            "meter": entry.meter, "song": song_digest,
            "song_is": "beats" if entry.beats is not None else "audio" if entry.audio is not None else None}
    return _digest({"code": code_fingerprint(), "motion": motion_digest, "grid": grid,
                    "encoder": encoder_config, "n_phases": n_phases})


_NAME = "{motion}"   # the motion's path in a cached message, filled in for the file that hits


def _to_entry(result, entry: CorpusEntry, n_phases: int, d: int) -> tuple[dict, dict]:
    """A result as cache arrays and record (the file's own name taken out of messages)."""
    name = str(entry.motion)
    face = None if result.face is None else {k: v for k, v in result.face.items() if k != "vowels"}
    arrays = {} if result.face is None else {"face_vowels": np.asarray(result.face["vowels"])}   # its own dtype
    if isinstance(result, LeftOut):
        return arrays, {"left_out": result.reason.replace(name, _NAME), "face": face}
    arrays.update({"curves": result.curves, "change": result.change, "lam": result.lam,
                   "noise_var": result.noise_var, "index": result.index})
    record = {"n_still": result.n_still, "tempo": result.tempo, "grid_source": result.grid_source,
              "warning": result.warning.replace(name, _NAME), "stage": result.stage, "face": face,
              "n_phases": n_phases, "d": d}
    return arrays, record


def _from_entry(arrays: dict, record: dict, entry: CorpusEntry):
    name = str(entry.motion)
    face = record["face"]
    if face is not None:
        face = dict(face, vowels=arrays["face_vowels"], expr={k: tuple(v) for k, v in face["expr"].items()})
    if "left_out" in record:
        return LeftOut(str(record["left_out"]).replace(_NAME, name), face)
    return MotionBars(curves=arrays["curves"], change=arrays["change"], lam=arrays["lam"],
                      noise_var=arrays["noise_var"], index=arrays["index"], n_still=int(record["n_still"]),
                      tempo=float(record["tempo"]), grid_source=str(record["grid_source"]),
                      warning=str(record["warning"]).replace(_NAME, name), stage=dict(record["stage"]), face=face)


def _face_usable(arrays, record) -> bool:
    face = record.get("face", 0)
    if face is None:
        return "face_vowels" not in arrays
    v = arrays.get("face_vowels")
    return (isinstance(face, dict) and v is not None and v.shape == (5,) and isinstance(face.get("expr"), dict)
            and all(isinstance(face.get(k), (int, float)) for k in ("rate", "cv", "n_blinks", "winks")))


def _usable(n_phases: int, d: int):
    """The check a cached motion entry must pass: the layout this code writes, finite values."""
    def check(arrays, record):
        if not _face_usable(arrays, record):
            return False
        if "left_out" in record:
            return isinstance(record["left_out"], str) and set(arrays) <= {"face_vowels"}
        c = arrays.get("curves")
        if c is None or c.dtype != np.float64 or c.ndim != 3 or c.shape[1:] != (n_phases, d) or not len(c):
            return False
        n = len(c)
        shapes = {"change": (n, d), "lam": (n,), "noise_var": (n,), "index": (n,)}
        if any(arrays.get(k) is None or arrays[k].shape != s for k, s in shapes.items()):
            return False
        if arrays["index"].dtype != np.int64 or any(arrays[k].dtype != np.float64 for k in shapes if k != "index"):
            return False
        if not all(np.isfinite(arrays[k]).all() for k in ("curves", "change", "lam", "noise_var")):
            return False
        stage = record.get("stage")
        return (isinstance(record.get("tempo"), float) and isinstance(record.get("n_still"), int)
                and isinstance(record.get("grid_source"), str) and isinstance(record.get("warning"), str)
                and isinstance(stage, dict) and all(isinstance(v, (int, float)) for v in stage.values()))
    return check


#: Modules a pool's workers import before their first task (see compute.PoolRunner).
PRELOAD = ("gpchoreo.learn.motion_bars", "gpchoreo.learn.gp", "gpchoreo.learn.bars", "gpchoreo.music.motion_beats",
           "gpchoreo.body.skeleton", "gpchoreo.body.pose", "scipy.interpolate", "scipy.spatial")


def _song_usable(arrays, record):
    t, b = arrays.get("times"), arrays.get("beat_numbers")
    return (t is not None and b is not None and t.dtype == np.float64 and b.dtype == np.int64
            and t.ndim == 1 and t.shape == b.shape)


# ---------------------------------------------------------------------------------------------
# The whole corpus

def corpus_models(entries, encoder, n_phases: int, compute) -> list:
    """Every entry's :class:`MotionBars` or :class:`LeftOut`, in corpus order.

    Cached results are used where their key matches (:func:`motion_key`); the rest run as tasks
    on ``compute``'s runner (:mod:`gpchoreo.learn.compute`): one per song to track, then one per
    motion (a motion with a song waits for its song's grid).

    Parameters
    ----------
    entries : list of CorpusEntry
    encoder : PoseEncoder
    n_phases : int
    compute : ComputeOptions
    """
    from ..io.cache import ArrayCache
    from ..io.progress import progress
    from ..music.beatgrid import BeatGrid, read_grid
    from .compute import runner_for

    cfg = encoder.get_config()
    d = encoder.n_dims_
    cache = ArrayCache(compute.cache_dir) if compute.cache else None
    remote = compute.client is not None
    results = [None] * len(entries)
    keys = [None] * len(entries)
    songs = {}       # audio path -> [digest, grid or None, waiting entry indices]
    ready = []       # entry indices whose task can start
    for i, e in enumerate(entries):
        song_digest = None
        s = songs.setdefault(str(e.audio), [None, None, []]) if e.beats is None and e.audio is not None else None
        try:
            motion_digest = _file_digest(e.motion) if cache is not None else None
            if e.beats is not None:
                song_digest = _file_digest(e.beats) if cache is not None else None
            elif s is not None:
                if s[0] is None and cache is not None:
                    s[0] = _file_digest(e.audio)
                song_digest = s[0]
        except OSError:
            motion_digest = None      # the task says what is wrong with the file
        if cache is not None and motion_digest is not None:
            keys[i] = motion_key(e, motion_digest, cfg, n_phases, song_digest)
            hit = cache.get(MOTION_KIND, keys[i], _usable(n_phases, d))
            if hit is not None:
                results[i] = _from_entry(*hit, e)
                continue
        if s is not None:
            s[2].append(i)
        else:
            ready.append(i)

    def grid_of(e):
        if e.beats is not None:
            try:
                return read_grid(e.beats)
            except Exception:  # noqa: BLE001 -- the task reports a bad beats file by its name
                return None
        return songs[str(e.audio)][1] if e.audio is not None else None

    def data_of(e):
        if not remote:
            return None
        try:
            return Path(e.motion).read_bytes()
        except OSError:
            return None

    n_tasks = len(ready) + sum(len(s[2]) for s in songs.values())
    if n_tasks == 0:
        return results
    runner = runner_for(compute, n_tasks, preload=PRELOAD)
    started = {}
    try:
        for audio, s in songs.items():
            if not s[2]:
                continue
            s[0] = _digest({"code": code_fingerprint(), "song": s[0]}) if cache is not None and s[0] else None
            hit = cache.get(SONG_KIND, s[0], _song_usable) if s[0] else None
            if hit is not None:
                s[1] = BeatGrid(hit[0]["times"], hit[0]["beat_numbers"])
                ready.extend(s[2])
            else:
                started[runner.submit(song_grid_task, audio, _read(audio) if remote else None)] = ("song", audio)
        for i in ready:
            started[runner.submit(motion_bars, entries[i], cfg, n_phases, grid_of(entries[i]),
                                  data_of(entries[i]))] = ("motion", i)
        bar = progress(total=n_tasks, desc="reading dances", unit="dance")
        while started:
            handle, out = runner.next_done()
            kind, what = started.pop(handle)
            if kind == "song":
                s = songs[what]
                s[1] = out if not isinstance(out, LeftOut) else None
                if isinstance(out, LeftOut):
                    for i in s[2]:
                        results[i] = LeftOut(out.reason)
                        bar.update(1)
                    continue
                if s[0]:
                    cache.put(SONG_KIND, s[0], {"times": np.asarray(out.times, dtype=np.float64),
                                                "beat_numbers": np.asarray(out.beat_numbers, dtype=np.int64)}, {})
                for i in s[2]:
                    started[runner.submit(motion_bars, entries[i], cfg, n_phases, out,
                                          data_of(entries[i]))] = ("motion", i)
                continue
            results[what] = out
            bar.update(1)
            if cache is not None and keys[what] is not None:
                cache.put(MOTION_KIND, keys[what], *_to_entry(out, entries[what], n_phases, d))
        bar.close()
    except BaseException:
        runner.close(wait=False)     # an interrupt or an error: do not wait for the other motions
        raise
    runner.close()
    return results


def _read(path) -> bytes | None:
    try:
        return Path(path).read_bytes()
    except OSError:
        return None

