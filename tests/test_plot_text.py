"""Japanese names in plots: drawn with an installed CJK font, else transliterated; never a glyph warning."""

import os
import shutil
import warnings

import pytest

from gpchoreo.cli import main
from gpchoreo.show import text


def test_a_japanese_song_title_plots_without_glyph_warnings(tmp_path, data_dir, capsys):
    song = tmp_path / "初音ミク ワールド.wav"
    shutil.copy(data_dir / "beats/gtzan/country.00000.wav", song)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["-q", "beats", str(song), "--bpm", "84", "--plot", str(tmp_path / "b.png")]) == 0
    glyphs = [str(w.message) for w in caught if "Glyph" in str(w.message) or "missing from" in str(w.message)]
    assert not glyphs, glyphs[:3]
    assert (tmp_path / "b.png").stat().st_size > 10_000
    assert "Glyph" not in capsys.readouterr().err


def test_without_a_cjk_font_names_are_transliterated(monkeypatch):
    codes = frozenset(range(32, 127))          # a font with ASCII only
    monkeypatch.setattr(text, "_charmaps", lambda: (codes, None))
    assert text.displayable("ミク.mp3") == "miku.mp3"
    assert text.displayable("好き！") .isascii()
    assert text.text_family() == ["DejaVu Sans"]


def test_with_a_cjk_font_names_stay_as_they_are():
    if not text.has_cjk_font():
        if os.environ.get("CI"):
            pytest.fail("CI installs fonts-noto-cjk (.ci/run): no CJK font was found")
        pytest.skip("no CJK font installed here")
    assert text.displayable("初音ミク") == "初音ミク"
    assert len(text.text_family()) == 2
