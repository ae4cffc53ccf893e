"""Training corpora: which motions to learn from and where each one's beat grid comes from.

A corpus is a list of :class:`CorpusEntry`. It can come from a folder of .vmd files, a
manifest in the schema of ``shared/data/corpus.toml`` (``[[dance]]`` tables with ``motions``,
optional ``audio`` + ``audio_start_frame``, optional ``bpm``), or files named on the command
line with options that apply to all of them.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..body.motion import MAX_AUDIO_START_FRAME
from ..errors import InvalidFileError, ParameterError

_DANCE_FIELDS = {"id", "motions", "audio", "audio_start_frame", "bpm", "offset", "beats", "meter",
                 "author", "song", "terms", "derivatives_ok"}


@dataclass
class CorpusEntry:
    """One motion to train on and the source of its beat grid.

    Attributes
    ----------
    motion : Path
        The .vmd file.
    dance_id : str
        Groups motions of the same dance (e.g. two model fits), used when leaving a dance out.
    audio : Path or None
        The song; its beat grid is tracked and shifted by ``audio_start_frame``.
    audio_start_frame : int
        The motion frame that plays at audio time 0.
    beats : Path or None
        A beat annotation file (audio time), shifted by ``audio_start_frame`` like ``audio``.
    bpm, offset : float or None
        A fixed tempo; ``offset`` is the first downbeat in seconds of motion time.
        With ``bpm`` but no ``offset`` the bar phase is found from the motion.
    meter : int or None
        Beats per bar when known.
    derivatives_ok : bool
        The motion's terms allow redistributing derived data (for the built-in style).
    """

    motion: Path
    dance_id: str = ""
    audio: Path | None = None
    audio_start_frame: int = 0
    beats: Path | None = None
    bpm: float | None = None
    offset: float | None = None
    meter: int | None = None
    derivatives_ok: bool = False
    credit: dict = field(default_factory=dict)


def _path_field(manifest: Path, table: int, key: str, value) -> Path:
    if not isinstance(value, str) or not value:
        raise InvalidFileError(manifest, f"dance #{table + 1}: '{key}' must be a path string, got {value!r}")
    p = (manifest.parent / value)
    if not p.is_file():
        raise InvalidFileError(manifest, f"dance #{table + 1}: '{key}' file not found: {p}")
    return p


def load_manifest(path) -> list[CorpusEntry]:
    """Read a corpus manifest (TOML, the schema of ``shared/data/corpus.toml``).

    Raises
    ------
    InvalidFileError
        For a file that is not TOML, a missing or unknown field, a wrong type, or a path that
        does not exist (named with the dance's position in the file).
    """
    path = Path(path)
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidFileError(path, f"not a valid TOML manifest: {exc}") from None
    except UnicodeDecodeError:
        raise InvalidFileError(path, "not a valid TOML manifest: not UTF-8 text") from None
    dances = doc.get("dance")
    if not isinstance(dances, list) or not dances:
        raise InvalidFileError(path, "manifest has no [[dance]] tables")
    entries: list[CorpusEntry] = []
    ids: dict[str, int] = {}
    seen: dict[Path, int] = {}
    for i, d in enumerate(dances):
        if not isinstance(d, dict):
            raise InvalidFileError(path, f"dance #{i + 1}: not a table")
        unknown = set(d) - _DANCE_FIELDS
        if unknown:
            raise InvalidFileError(path, f"dance #{i + 1}: unknown field(s) {', '.join(sorted(unknown))}")
        motions = d.get("motions")
        if not isinstance(motions, list) or not motions:
            raise InvalidFileError(path, f"dance #{i + 1}: 'motions' must be a non-empty list of paths")
        audio = _path_field(path, i, "audio", d["audio"]) if "audio" in d else None
        beats = _path_field(path, i, "beats", d["beats"]) if "beats" in d else None
        asf = d.get("audio_start_frame", 0)
        if not isinstance(asf, int) or isinstance(asf, bool) or not 0 <= asf <= MAX_AUDIO_START_FRAME:
            raise InvalidFileError(path, f"dance #{i + 1}: 'audio_start_frame' must be a frame number "
                                         f"0..{MAX_AUDIO_START_FRAME}, got {asf!r}")
        bpm = d.get("bpm")
        if bpm is not None and (not isinstance(bpm, (int, float)) or not 20 <= bpm <= 400):
            raise InvalidFileError(path, f"dance #{i + 1}: 'bpm' must be a number in 20..400, got {bpm!r}")
        offset = d.get("offset")
        if offset is not None and (not isinstance(offset, (int, float)) or not math.isfinite(offset)
                                   or abs(offset) > 86400):
            raise InvalidFileError(path, f"dance #{i + 1}: 'offset' must be a number of seconds, got {offset!r}")
        meter = d.get("meter")
        if meter is not None and (not isinstance(meter, int) or not 2 <= meter <= 12):
            raise InvalidFileError(path, f"dance #{i + 1}: 'meter' must be an integer 2..12, got {meter!r}")
        did = str(d.get("id", Path(motions[0]).stem))
        if did in ids:
            raise InvalidFileError(path, f"dance #{i + 1}: id {did!r} is also dance #{ids[did] + 1}'s "
                                         f"(ids tell dances apart when one is left out)")
        ids[did] = i
        credit = {k: d[k] for k in ("author", "song", "terms") if k in d}
        for m in motions:
            motion = _path_field(path, i, "motions", m)
            key = motion.resolve()
            if key in seen:
                raise InvalidFileError(path, f"dance #{i + 1}: {m} is listed twice (also in dance "
                                             f"#{seen[key] + 1}); its bars would count double")
            seen[key] = i
            entries.append(CorpusEntry(
                motion=motion, dance_id=did, audio=audio,
                audio_start_frame=asf, beats=beats, bpm=None if bpm is None else float(bpm),
                offset=None if offset is None else float(offset), meter=meter,
                derivatives_ok=bool(d.get("derivatives_ok", False)), credit=credit))
    return entries


def files_read(entries) -> list[Path]:
    """Every file that training on ``entries`` reads: motions, songs and beat files (outputs must avoid them)."""
    return [f for e in entries for f in (e.motion, e.audio, e.beats) if f is not None]


def collect_entries(inputs, audio=None, beats=None, bpm=None, offset=None, meter=None,
                    audio_start_frame=0) -> list[CorpusEntry]:
    """Turn command-line inputs (folders, manifests, .vmd files) into corpus entries.

    Options ``audio`` ... ``audio_start_frame`` apply to the .vmd files named directly; a song
    (``audio`` / ``beats``) only makes sense with a single motion.
    """
    entries: list[CorpusEntry] = []
    direct: list[Path] = []
    for raw in inputs:
        p = Path(raw)
        if p.is_dir():
            found = sorted(q for q in p.rglob("*") if q.suffix.lower() == ".vmd" and q.is_file())
            if not found:
                raise ParameterError(f"{p}: folder holds no .vmd files")
            for q in found:
                entries.append(CorpusEntry(motion=q, dance_id=q.stem, bpm=bpm, offset=offset, meter=meter))
        elif p.suffix.lower() == ".toml":
            if not p.is_file():
                raise ParameterError(f"{p}: manifest not found")
            entries.extend(load_manifest(p))
        elif p.suffix.lower() == ".vmd":
            if not p.is_file():
                raise ParameterError(f"{p}: file not found")
            direct.append(p)
        elif not p.exists():
            raise ParameterError(f"{p}: not found")
        else:
            raise ParameterError(f"{p}: not a .vmd file, a folder or a .toml manifest")
    if (audio is not None or beats is not None) and len(direct) != 1:
        raise ParameterError("--audio/--beats describe one song: name exactly one .vmd file with them")
    for q in direct:
        entries.append(CorpusEntry(motion=q, dance_id=q.stem, audio=Path(audio) if audio else None,
                                   beats=Path(beats) if beats else None, bpm=bpm, offset=offset,
                                   meter=meter, audio_start_frame=audio_start_frame))
    if not entries:
        raise ParameterError("no training inputs given")
    return entries
