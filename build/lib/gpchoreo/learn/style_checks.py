"""What a loaded style file must hold beyond shapes: finite, signed values and typed metadata.

A style file may come from anywhere. Everything the dance later relies on is checked at load, so a
bad file is refused with its name before any song is decoded, instead of failing later with a
misleading message (a NaN transition count once surfaced as "no cluster sequence satisfies the pins").
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import GpchoreoError, InvalidFileError

__all__ = ["check_values", "check_metadata"]

#: array -> what its values must be (besides finite): "positive", "non-negative", or None
SIGNS = {
    "lam": "positive", "noise_var": "positive", "member_lam": "positive", "member_noise_var": "positive",
    "feature_scale": "positive", "tempo_range": "positive", "spread": "non-negative",
    "transitions": "non-negative", "member_bar": "non-negative",
}


def check_values(style, path, arrays: dict) -> None:
    """InvalidFileError naming ``path`` for NaN/inf anywhere, a wrong sign, or phases off [0, 1).

    ``arrays`` is the file format's table (``style.ARRAYS``: name -> (dtype kind, number of dimensions)),
    passed in so that this module needs nothing from the one that loads the file.
    """
    for name, (kind, _) in arrays.items():
        a = getattr(style, name)
        if kind in ("f", "h") and not np.all(np.isfinite(a)):
            raise InvalidFileError(path, f"array '{name}' holds NaN or inf", "style arrays")
        rule = SIGNS.get(name)
        if rule == "positive" and a.size and not np.all(a > 0):
            raise InvalidFileError(path, f"array '{name}' must be > 0 (found {a.min():g})", "style arrays")
        if rule == "non-negative" and a.size and not np.all(a >= 0):
            raise InvalidFileError(path, f"array '{name}' must be >= 0 (found {a.min():g})", "style arrays")
    p = style.phases
    if not (np.all(p >= 0) and np.all(p < 1) and np.all(np.diff(p) > 0)):
        raise InvalidFileError(path, "array 'phases' must increase within [0, 1)", "style arrays")
    lo, hi = style.tempo_range
    if lo > hi:
        raise InvalidFileError(path, f"tempo_range {lo:g}..{hi:g} BPM runs backwards", "style arrays")


def _fail(path, field: str, want: str, got) -> None:
    raise InvalidFileError(path, f"metadata field '{field}' must be {want}, got {type(got).__name__}", "metadata")


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def check_metadata(meta: dict, path, n_dims: int) -> None:
    """InvalidFileError naming ``path`` when a metadata field has the wrong type or the encoder is broken.

    Parameters
    ----------
    meta : dict
        The style's JSON metadata.
    path : str or PathLike
        Named in the message.
    n_dims : int
        The pose dimension of the style's curves; the encoder must produce exactly this.
    """
    for field, want in (("name", str), ("description", str)):
        if field in meta and not isinstance(meta[field], want):
            _fail(path, field, "text", meta[field])
    for field in ("n_bars", "seed"):
        if field in meta and not (isinstance(meta[field], int) and not isinstance(meta[field], bool)):
            _fail(path, field, "a whole number", meta[field])
    if "credits" in meta and not (isinstance(meta["credits"], list) and all(isinstance(c, str) for c in meta["credits"])):
        _fail(path, "credits", "a list of names", meta["credits"])
    if "bic_history" in meta and not (isinstance(meta["bic_history"], list)
                                      and all(_number(v) for v in meta["bic_history"])):
        _fail(path, "bic_history", "a list of numbers", meta["bic_history"])
    if "face" in meta:
        from .face_stats import check_face_metadata
        check_face_metadata(meta["face"], path)
    sources = meta.get("sources", [])
    if not isinstance(sources, list):
        _fail(path, "sources", "a list", sources)
    for i, src in enumerate(sources):
        if not isinstance(src, dict):
            _fail(path, f"sources[{i}]", "a table", src)
        for field in ("path", "dance_id", "grid", "author", "song", "terms"):
            if field in src and not isinstance(src[field], str):
                _fail(path, f"sources[{i}].{field}", "text", src[field])
        if "tempo_bpm" in src and not (_number(src["tempo_bpm"]) and src["tempo_bpm"] > 0):
            _fail(path, f"sources[{i}].tempo_bpm", "a positive number", src["tempo_bpm"])
        stage = src.get("stage", {})
        if not (isinstance(stage, dict) and all(isinstance(k, str) and _number(v) for k, v in stage.items())):
            _fail(path, f"sources[{i}].stage", "a table of numbers", stage)
    from ..body.pose import PoseEncoder

    config = meta.get("encoder")
    for field in ("bones", "position_bones"):
        names = config.get(field) if isinstance(config, dict) else None
        if not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
            _fail(path, f"encoder.{field}", "a list of bone names", names)
    try:
        encoder = PoseEncoder.from_config(config)
        dims = encoder.n_dims_
    except (GpchoreoError, KeyError, TypeError, ValueError) as exc:
        raise InvalidFileError(path, f"broken encoder configuration: {exc}", "metadata") from None
    if dims != n_dims:
        raise InvalidFileError(path, f"the encoder makes {dims}-dimensional poses but the curves have {n_dims}",
                               "metadata")
