"""Turning a dense motion into the .vmd a creator loads: keys (full or reduced), model name, IK on."""

from __future__ import annotations

from ..io.vmd import ShowIkKey, VmdMotion, encode_name, motion_to_vmd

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
    if keys == "reduced":
        from .keyreduce import reduce_keys
        vmd = reduce_keys(motion)
        vmd.model_name_raw = encode_name(model_name or "", 20, "model name")
    else:
        vmd = motion_to_vmd(motion, model_name=model_name)
    if morphs is not None:
        vmd.morph_keys = morphs
    return enable_ik(vmd)
