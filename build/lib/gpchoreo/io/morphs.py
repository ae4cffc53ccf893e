"""Morph (facial expression) keys of a .vmd as plain arrays: build them, name them, sample them per frame.

A morph key is (name, frame, weight): the named morph of the model holds ``weight`` (0..1) at that 30 fps frame
and, as MMD plays it, changes linearly to the next key of the same morph (morph keys carry no curve). Before
its first key a morph holds that key's weight, after its last the last one's.
"""

from __future__ import annotations

import numpy as np

from .vmd import MORPH_DTYPE, VmdMotion, decode_name, encode_name

__all__ = ["make_morph_keys", "morph_key_names", "sample_morphs", "merge_morph_keys"]


def make_morph_keys(names, frames, weights) -> np.ndarray:
    """A morph key array sorted by frame (stable: the given order within a frame).

    Parameters
    ----------
    names : sequence of str, length n
        Morph names (Shift-JIS, at most 15 bytes: longer ones are cut on a character boundary).
    frames : array of int, shape (n,)
        30 fps frames, >= 0.
    weights : array of float, shape (n,)
        Morph weights, 0..1.

    Returns
    -------
    ndarray of MORPH_DTYPE, shape (n,)
    """
    frames = np.asarray(frames, dtype=np.int64)
    weights = np.asarray(weights, dtype=np.float64)
    if not (len(names) == len(frames) == len(weights)):
        raise ValueError("names, frames and weights differ in length")
    keys = np.zeros(len(frames), dtype=MORPH_DTYPE)
    if len(frames):
        cache = {}
        raw = [cache.setdefault(n, encode_name(n, 15, "morph name")) for n in names]
        keys["name"] = np.array(raw, dtype="S15").view("V15")
        keys["frame"] = frames
        keys["weight"] = weights
    return keys[np.argsort(keys["frame"], kind="stable")]


def morph_key_names(keys: np.ndarray) -> list[str]:
    """The decoded name of every morph key, shape (n,)."""
    uniq, inv = np.unique(keys["name"], return_inverse=True) if len(keys) else (np.array([]), np.array([], int))
    names = [decode_name(u) for u in uniq]
    return [names[i] for i in inv.reshape(-1)]


def sample_morphs(source, names, n_frames: int) -> np.ndarray:
    """Per-frame weights of some morphs, linear between each morph's keys, shape (n_frames, len(names)).

    Parameters
    ----------
    source : VmdMotion or ndarray of MORPH_DTYPE
    names : sequence of str
        Morphs to sample; a morph without keys is 0 throughout.
    n_frames : int
        Frames 0 .. n_frames - 1 (30 fps).

    Notes
    -----
    Two keys of one morph on one frame: the later in the file wins, as MMD plays it.
    """
    keys = source.morph_keys if isinstance(source, VmdMotion) else source
    out = np.zeros((max(0, int(n_frames)), len(names)))
    if not len(keys) or not len(out):
        return out
    key_names = np.array(morph_key_names(keys), dtype=object)
    frames = np.arange(len(out), dtype=np.float64)
    for j, name in enumerate(names):
        sel = np.nonzero(key_names == name)[0]
        if not len(sel):
            continue
        f = keys["frame"][sel].astype(np.int64)
        w = keys["weight"][sel].astype(np.float64)
        order = np.argsort(f, kind="stable")
        f, w = f[order], w[order]
        last = np.r_[f[1:] != f[:-1], True]      # the last key of each frame
        out[:, j] = np.interp(frames, f[last], w[last])
    return out


def merge_morph_keys(vmd: VmdMotion, keys: np.ndarray) -> VmdMotion:
    """``vmd`` with ``keys`` as its morph section (sorted by frame); the section count grows to hold it."""
    vmd.morph_keys = np.ascontiguousarray(keys, dtype=MORPH_DTYPE)
    vmd.n_sections = max(vmd.n_sections, 2)
    return vmd
