"""Repeated-bar detection: a synthetic A B A B song cut from real audio, songs without repetition,
determinism, degenerate inputs."""

from __future__ import annotations

import numpy as np
import pytest

from gpchoreo.music.beatgrid import BeatGrid
from gpchoreo.music.structure import analyse_structure, find_sections, repeated_bars, resolve_sources

SR = 22050
N_SEG = 8  # bars per section


@pytest.fixture(scope="module")
def wavefile(data_dir):
    from gpchoreo.music.tracking import track_beats
    from gpchoreo.io.audio import load_audio

    y, sr = load_audio(data_dir / "songs" / "wavefile_short.mp3", sr=SR)
    return y, sr, track_beats(y, sr)


def _cut(y, sr, bars, first, n):
    """Samples of bars first..first+n-1 (cut at the grid's bar lines)."""
    a = int(round(bars[first, 0] * sr))
    b = int(round(bars[first + n - 1, 1] * sr))
    return y[a:b]


def _abab(wavefile, a0=20, b0=36):
    """A = 8 bars from bar a0, B = 8 other bars from b0, laid out A B A B, with a fixed-tempo grid whose
    tempo is that of the cut audio (so the grid drifts a little against the real beats, as a tracked one
    would)."""
    y, sr, grid = wavefile
    bars = grid.bars
    A, B = _cut(y, sr, bars, a0, N_SEG), _cut(y, sr, bars, b0, N_SEG)
    song = np.concatenate([A, B, A, B])
    bpm = 60.0 * 4 * (2 * N_SEG) / ((A.size + B.size) / sr)
    g = BeatGrid.from_bpm(bpm, offset=0.0, meter=4, duration=song.size / sr)
    return song, g


def test_abab_second_a_maps_to_first_a_and_second_b_to_first_b(wavefile):
    song, g = _abab(wavefile)
    assert g.n_bars == 4 * N_SEG
    rep = repeated_bars(song, SR, g)
    # second A (bars 16..23) -> first A (0..7), at lag 16; second B (24..31) -> first B (8..15)
    for j in range(2 * N_SEG, 4 * N_SEG):
        assert rep.get(j) == j - 2 * N_SEG, (j, rep.get(j))
    # nothing in the first A B is a repeat (A and B are different music)
    assert not any(j < 2 * N_SEG for j in rep), sorted(rep)
    assert all(i < j for j, i in rep.items())


def test_third_occurrence_points_to_the_first(wavefile):
    y, sr, grid = wavefile
    bars = grid.bars
    A, B = _cut(y, sr, bars, 20, N_SEG), _cut(y, sr, bars, 36, N_SEG)
    song = np.concatenate([A, B, A, A])
    bpm = 60.0 * 4 * (2 * N_SEG) / ((A.size + B.size) / sr)
    g = BeatGrid.from_bpm(bpm, offset=0.0, meter=4, duration=song.size / sr)
    rep = repeated_bars(song, SR, g)
    for j in range(3 * N_SEG, 4 * N_SEG):  # the third A repeats the first, not the second
        assert rep.get(j) == j - 3 * N_SEG, (j, rep.get(j))


def test_shuffled_bars_have_few_repeats(wavefile):
    """The real bars of the song in a random order: no section repeats in order."""
    y, sr, grid = wavefile
    bars = grid.bars
    order = np.random.default_rng(0).permutation(grid.n_bars)
    pieces = [_cut(y, sr, bars, int(k), 1) for k in order]
    song = np.concatenate(pieces)
    bpm = 60.0 * 4 * len(pieces) / (song.size / sr)
    g = BeatGrid.from_bpm(bpm, offset=0.0, meter=4, duration=song.size / sr)
    rep = repeated_bars(song, SR, g)
    assert len(rep) <= 0.1 * g.n_bars, sorted(rep.items())


def test_noise_with_click_track_has_no_repeats():
    rng = np.random.default_rng(1)
    dur, bpm = 60.0, 120.0
    y = 0.1 * rng.standard_normal(int(dur * SR)).astype(np.float32)
    for t in np.arange(0.0, dur, 60.0 / bpm):
        k = int(t * SR)
        y[k:k + 200] += np.hanning(200).astype(np.float32)
    g = BeatGrid.from_bpm(bpm, offset=0.0, meter=4, duration=dur)
    st = analyse_structure(y, SR, g)
    assert st.similarity.shape == (g.n_bars, g.n_bars)
    assert len(st.repeats) <= 2, sorted(st.repeats.items())


def test_deterministic(wavefile):
    song, g = _abab(wavefile)
    s1 = analyse_structure(song, SR, g)
    s2 = analyse_structure(song.copy(), SR, g)
    assert s1.repeats == s2.repeats
    assert s1.sections == s2.sections
    assert np.array_equal(s1.similarity, s2.similarity)


def test_degenerate_inputs():
    g = BeatGrid.from_bpm(120.0, offset=0.0, meter=4, duration=60.0)
    assert repeated_bars(np.zeros(60 * SR, dtype=np.float32), SR, g) == {}  # silence
    short = BeatGrid.from_bpm(120.0, offset=0.0, meter=4, duration=14.0)  # 7 bars < 2 * 4
    assert short.n_bars < 8
    y = np.random.default_rng(0).standard_normal(14 * SR).astype(np.float32)
    assert repeated_bars(y, SR, short) == {}
    assert repeated_bars(np.zeros(0, dtype=np.float32), SR, g) == {}


def test_sections_and_sources_on_a_known_matrix():
    """A hand-made matrix: bars 8..11 equal 0..3 and bars 12..15 equal 8..11 (so also 0..3)."""
    n = 16
    s = np.zeros((n, n))
    np.fill_diagonal(s, 1.0)
    for j in range(8, 12):
        s[j, j - 8] = s[j - 8, j] = 0.9
    for j in range(12, 16):
        s[j, j - 4] = s[j - 4, j] = 0.9
        s[j, j - 12] = s[j - 12, j] = 0.9
    sec = find_sections(s, 0.5, min_run=4)
    assert (8, 11, 0, 3) in sec and (12, 15, 8, 11) in sec and (12, 15, 0, 3) in sec
    src = resolve_sources(sec, n)
    assert src == {**{j: j - 8 for j in range(8, 12)}, **{j: j - 12 for j in range(12, 16)}}
    # a run of 3 (< min_run) is not a section; a single miss inside a run is bridged
    s2 = np.zeros((n, n))
    for j in range(8, 11):
        s2[j, j - 8] = 0.9
    assert find_sections(s2, 0.5, 4) == []
    for j in (8, 9, 11, 12):
        s2[j, j - 8] = 0.9
    s2[10, 2] = 0.0
    assert find_sections(s2, 0.5, 4) == [(8, 12, 0, 4)]
