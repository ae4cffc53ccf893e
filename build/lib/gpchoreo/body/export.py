"""Turning a dense motion into the .vmd a creator loads: keys (full or reduced), model name, IK on."""

from __future__ import annotations

import numpy as np

from ..io.vmd import ShowIkKey, VmdMotion, encode_model_name, encode_name, motion_to_vmd

#: IK bones of the standard set that a generated dance relies on (feet follow the 足ＩＫ targets).
IK_BONES = ("左足ＩＫ", "右足ＩＫ", "左つま先ＩＫ", "右つま先ＩＫ")


def enable_ik(vmd: VmdMotion) -> VmdMotion:
    """Add a show/IK key at frame 0: model shown, the standard leg and toe IK on."""
    key = ShowIkKey(frame=0, show=1, ik=[(encode_name(n, 20, "IK bone name"), 1) for n in IK_BONES])
    vmd.show_ik_keys = [k for k in vmd.show_ik_keys if k.frame != 0] + [key]
    vmd.show_ik_keys.sort(key=lambda k: k.frame)
    vmd.n_sections = max(vmd.n_sections, 6)
    return vmd


def dance_to_vmd(motion, model_name: str, keys: str = "full", morphs=None) -> VmdMotion:
    """A VMD for a generated motion: every bone of the motion, leg IK on at frame 0, and its face if given.

    Parameters
    ----------
    motion : Motion
    model_name : str
        Written into the header (cut to 20 Shift-JIS bytes).
    keys : {"full", "reduced"}
        One linear key per frame and bone, or reduced keys with fitted Bezier curves.
    morphs : ndarray of MORPH_DTYPE, optional
        Morph keys (a face, :func:`gpchoreo.make.face.make_face`) for the morph section.
    """
    held = held_frames(motion)
    if keys == "reduced":
        vmd = _reduced_between_holds(motion, held)
        vmd.model_name_raw = encode_model_name(model_name)
    else:
        vmd = motion_to_vmd(motion, model_name=model_name, keep=None if not held.any() else ~held)
    if morphs is not None:
        vmd.morph_keys = morphs
    return enable_ik(vmd)


def held_frames(motion) -> np.ndarray:
    """Frames inside a held pose: every bone exactly as on the frame before and the frame after.

    A key there adds nothing (the keys at the hold's ends replay it exactly under any interpolation),
    and a silent lead-in (``--audio-start-frame 108000``: an hour before the song) would otherwise cost
    a key per frame and bone. Full keys drop them all (a dance's held intro before its first downbeat
    and outro after its last bar too: the same replay from fewer keys); a dance that moves on every
    frame has none, so its keys stay as they were.

    Returns
    -------
    ndarray of bool, shape (n_frames,)
    """
    n = motion.n_frames
    same = np.zeros(max(n - 1, 0), dtype=bool)   # frame i+1 equals frame i
    if n > 1:
        same = np.all(motion.positions[1:] == motion.positions[:-1], axis=(1, 2)) & \
            np.all(motion.quaternions[1:] == motion.quaternions[:-1], axis=(1, 2))
    held = np.zeros(n, dtype=bool)
    if n > 2:
        held[1:-1] = same[:-1] & same[1:]
    return held


def _reduced_between_holds(motion, held: np.ndarray):
    """Reduced keys of each moving stretch between long held poses (the holds need no keys inside).

    Only holds longer than the reduction's longest segment (``MAX_SPAN`` frames) are cut out: the
    reduction keys a shorter hold at its ends already, and cutting there too would only move the fit's
    keys (a dance's held intro and outro keep their bytes).
    """
    from .keyreduce import MAX_SPAN, reduce_keys

    edges = np.flatnonzero(np.diff(np.r_[False, held, False].astype(np.int8)))
    runs = edges.reshape(-1, 2)                                  # [first held frame, after the last)
    runs = runs[runs[:, 1] - runs[:, 0] >= MAX_SPAN]
    if not len(runs):
        return reduce_keys(motion)
    # a moving stretch runs from a hold's last frame to the next hold's first frame, both keyed
    starts = np.r_[0, runs[:, 1]]                  # frame 0 and each hold's last frame
    stops = np.r_[runs[:, 0], motion.n_frames]     # after each hold's first frame, and the end
    parts = [reduce_keys(motion.frames(a, b)) for a, b in zip(starts, stops)]
    vmd = parts[0]
    vmd.bone_keys = np.concatenate([v.bone_keys for v in parts])
    return vmd
