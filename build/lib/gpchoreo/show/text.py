"""Text in plots: Japanese bone, model and song names drawn with a font that has them, or transliterated.

MMD material is mostly Japanese. matplotlib's default font has no kana or kanji: it would draw empty
boxes and warn once per missing glyph. When a CJK font is installed (Debian/Ubuntu: ``fonts-noto-cjk``;
any font whose name says CJK, Gothic or Mincho works) it is put behind the default font as a fallback;
otherwise the characters no font can draw are transliterated to ASCII (``anyascii``), with no warnings.
"""

from __future__ import annotations

import contextlib
import functools

__all__ = ["displayable", "text_family", "has_cjk_font"]

_CJK_NAMES = ("CJK", "Gothic", "Mincho", "Droid Sans Fallback", "WenQuanYi", "Source Han")


@functools.lru_cache(maxsize=1)
def _charmaps():
    """(code points the default font and the first installed CJK font can draw, that font's family)."""
    from matplotlib import font_manager
    from matplotlib.ft2font import FT2Font

    files = [font_manager.findfont(font_manager.FontProperties(family="DejaVu Sans"))]
    cjk = _cjk_fonts(font_manager)
    files += cjk[:1]
    codes = set()
    for fn in files:
        with contextlib.suppress(Exception):
            codes.update(FT2Font(fn).get_charmap())
    return frozenset(codes), (font_manager.FontProperties(fname=cjk[0]).get_name() if cjk else None)


def _cjk_fonts(font_manager) -> list:
    """Files of installed CJK fonts, registering any that matplotlib's font cache predates."""
    found = sorted({f.fname for f in font_manager.fontManager.ttflist if any(k in f.name for k in _CJK_NAMES)})
    if found:
        return found
    # matplotlib keeps its font list in a cache written when it first ran; a font installed since then
    # (apt-get install fonts-noto-cjk) is only on disk
    for fn in font_manager.findSystemFonts():
        if any(k.lower() in fn.lower() for k in ("cjk", "ipaex", "ipag", "takao", "vlgothic", "sourcehan")):
            with contextlib.suppress(Exception):
                font_manager.fontManager.addfont(fn)
    return sorted({f.fname for f in font_manager.fontManager.ttflist if any(k in f.name for k in _CJK_NAMES)})


def has_cjk_font() -> bool:
    """True when a font that draws Japanese is installed."""
    return _charmaps()[1] is not None


def displayable(text) -> str:
    """``text`` with every character no installed font can draw transliterated to ASCII.

    Examples
    --------
    Without a CJK font, ``displayable("ミク.mp3")`` is ``"miku.mp3"``; with one, it is unchanged.
    """
    from anyascii import anyascii

    codes, _ = _charmaps()
    out = []
    for ch in str(text):
        if ord(ch) in codes or ch in "\n\t ":
            out.append(ch)
        else:
            out.append("".join(c for c in anyascii(ch) if ord(c) in codes) or "?")
    return "".join(out)


def text_family() -> list:
    """The font family list for plot text: the default font, then the CJK font if one is installed."""
    _, cjk = _charmaps()
    return ["DejaVu Sans"] + ([cjk] if cjk else [])
