"""MMD's standard bone names and the English aliases gpchoreo uses in code and messages.

Names are exactly as MMD spells them (full-width ＩＫ included). ``ALIASES`` maps the
Japanese name to the English alias; ``NAMES`` maps back.
"""

from __future__ import annotations

#: Japanese MMD bone name -> English alias.
ALIASES: dict[str, str] = {
    "全ての親": "parent_all",
    "センター": "center",
    "グルーブ": "groove",
    "腰": "waist",
    "上半身": "upper_body",
    "上半身2": "upper_body2",
    "首": "neck",
    "頭": "head",
    "両目": "eyes",
    "左目": "eye_l",
    "右目": "eye_r",
    "下半身": "lower_body",
    "左肩P": "shoulder_p_l",
    "右肩P": "shoulder_p_r",
    "左肩": "shoulder_l",
    "右肩": "shoulder_r",
    "左腕": "arm_l",
    "右腕": "arm_r",
    "左腕捩": "arm_twist_l",
    "右腕捩": "arm_twist_r",
    "左ひじ": "elbow_l",
    "右ひじ": "elbow_r",
    "左手捩": "wrist_twist_l",
    "右手捩": "wrist_twist_r",
    "左手首": "wrist_l",
    "右手首": "wrist_r",
    "左足": "leg_l",
    "右足": "leg_r",
    "左ひざ": "knee_l",
    "右ひざ": "knee_r",
    "左足首": "ankle_l",
    "右足首": "ankle_r",
    "左つま先": "toe_l",
    "右つま先": "toe_r",
    "左足ＩＫ": "leg_ik_l",
    "右足ＩＫ": "leg_ik_r",
    "左つま先ＩＫ": "toe_ik_l",
    "右つま先ＩＫ": "toe_ik_r",
}

#: English alias -> Japanese MMD bone name.
NAMES: dict[str, str] = {v: k for k, v in ALIASES.items()}


def alias(name: str) -> str:
    """English alias of a Japanese bone name (the name itself when it has none)."""
    return ALIASES.get(name, name)


def japanese(name: str) -> str:
    """Japanese MMD name for an alias or a Japanese name."""
    return NAMES.get(name, name)
