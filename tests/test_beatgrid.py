"""BeatGrid logic and the beat file formats."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpchoreo.music.beatgrid import BeatGrid
from gpchoreo.errors import InvalidFileError, ParameterError
from gpchoreo.music.beatgrid import read_grid, write_grid


def test_bars_of_a_4_4_grid_and_the_last_bar_rule():
    g = BeatGrid(np.arange(10) * 0.5, [1, 2, 3, 4, 1, 2, 3, 4, 1, 2])
    assert g.meter == 4 and g.n_bars == 2
    np.testing.assert_allclose(g.bars, [[0, 2], [2, 4]])
    np.testing.assert_allclose(g.downbeats, [0, 2, 4])
    # a full last bar closes by extrapolating one median period past the last beat
    g2 = BeatGrid(np.arange(8) * 0.5, [1, 2, 3, 4, 1, 2, 3, 4])
    np.testing.assert_allclose(g2.bars, [[0, 2], [2, 4]])
    np.testing.assert_allclose(g2.bar_beats(1), [2, 2.5, 3, 3.5])
    assert g.tempo == pytest.approx(120)


def test_pickup_and_3_4_and_tempo_change():
    t = np.concatenate([[0.0, 0.5], 1.0 + np.arange(6) * 0.5, 4.0 + np.arange(7) * 0.8])
    n = [2, 3] + [1, 2, 3] * 2 + [1, 2, 3, 1, 2, 3, 1]
    g = BeatGrid(t, n)
    assert g.meter == 3
    assert g.n_bars == 4  # the pickup is no bar; the last downbeat has no full bar after it
    dur = g.bars[:, 1] - g.bars[:, 0]
    np.testing.assert_allclose(dur, [1.5, 1.5, 2.4, 2.4])
    bar, phase = g.bar_phase([1.0, 1.75, 4.0 + 1.2, 0.2, 100.0])
    np.testing.assert_array_equal(bar, [0, 0, 2, -1, -1])
    np.testing.assert_allclose(phase[:3], [0, 0.5, 0.5])


def test_shift_downbeat_moves_bar_lines():
    g = BeatGrid.from_bpm(120, 0.0, 4, 4.0)
    s = g.shift_downbeat(1)
    np.testing.assert_array_equal(s.beat_numbers[:6], [4, 1, 2, 3, 4, 1])
    np.testing.assert_allclose(s.downbeats[:2], [0.5, 2.5])
    assert s.shift_downbeat(-1) == g
    assert g.shift_downbeat(4) == g


def test_shift_downbeat_from_a_time_moves_only_the_bar_lines_after_it():
    g = BeatGrid.from_bpm(120, 0.5, 4, 20.0)   # bar lines at 0.5, 2.5, 4.5, ...
    late = g.shift_downbeat(1, 9.0)
    np.testing.assert_allclose(late.downbeats, np.where(g.downbeats >= 9.0, g.downbeats + 0.5, g.downbeats))
    np.testing.assert_array_equal(late.beat_numbers[17:23], [1, 2, 3, 4, 5, 1])  # the seam bar: five beats
    early = g.shift_downbeat(-1, 9.0)
    d = np.append(g.downbeats, 20.5)          # the bar line past the end comes in on the last beat
    np.testing.assert_allclose(early.downbeats, np.where(d >= 9.0, d - 0.5, d))
    assert early.shift_downbeat(1, 8.9) == g   # undone from the moved bar line on
    # from a time at or before the first beat: the whole song's bar lines
    for k in (-5, -1, 1, 2, 7):
        assert np.array_equal(g.shift_downbeat(k, 0.0).downbeat_indices, g.shift_downbeat(k).downbeat_indices)
    # a bar line exactly at the time moves
    assert g.shift_downbeat(1, 8.5).downbeats[4] == pytest.approx(9.0)
    assert g.shift_downbeat(3, 99.0) == g


def test_from_bpm_and_offset():
    g = BeatGrid.from_bpm(100, 1.0, 3, 10.0)
    assert g.times[0] == pytest.approx(0.4) and g.beat_numbers[0] == 3  # pickup before the offset
    np.testing.assert_allclose(g.downbeats[0], 1.0)
    assert g.meter == 3 and g.tempo == pytest.approx(100)
    assert g.times[-1] <= 10.0
    np.testing.assert_allclose(g.offset(0.25).times, g.times + 0.25)
    with pytest.raises(ParameterError):
        BeatGrid.from_bpm(0, 0, 4, 10)
    with pytest.raises(ParameterError):
        BeatGrid.from_bpm(120, 0, 4, None)


@pytest.mark.parametrize("times,numbers", [([], []), ([0, 1, 1], [1, 2, 3]), ([0, np.nan], [1, 2]),
                                           ([0, 1], [0, 1]), ([0, 1], [1, 2.5]), ([0, 1], [1])])
def test_validation(times, numbers):
    with pytest.raises(ParameterError):
        BeatGrid(np.asarray(times, float), np.asarray(numbers))


@settings(max_examples=30, deadline=None)
@given(st.integers(2, 7), st.integers(0, 6), st.floats(60, 200), st.floats(0, 2), st.integers(-9, 9))
def test_fixed_grids_property(meter, first, bpm, offset, k):
    g = BeatGrid.from_bpm(bpm, offset, meter, 30.0)
    assert g.meter == meter
    assert np.all(np.diff(g.bars, axis=0)[:, 0] > 0)
    np.testing.assert_allclose(g.bars[:, 1] - g.bars[:, 0], meter * 60 / bpm, rtol=1e-9)
    s = g.shift_downbeat(k)
    assert s.meter == meter
    assert np.all((s.beat_numbers - 1) % meter == (g.beat_numbers - 1 - k) % meter)


def test_round_trip_and_formats(tmp_path, data_dir):
    g = read_grid(data_dir / "beats/ballroom/Media-105901.beats")
    assert g.meter == 3 and len(g) == 40
    p = tmp_path / "x.beats"
    write_grid(g, p)
    assert read_grid(p) == g
    assert read_grid(data_dir / "beats/madmom_tests/sample.beats").meter == 4
    # times only -> numbered by meter
    (tmp_path / "t.txt").write_text("0.5\n1.0\n1.5\n2.0\n")
    np.testing.assert_array_equal(read_grid(tmp_path / "t.txt", meter=3).beat_numbers, [1, 2, 3, 1])
    # Audacity labels (start, end, label) incl. a spectral line
    (tmp_path / "a.txt").write_text("0.5\t0.5\t1\n\\\t100\t2000\n1.0\t1.0\t2\n1.5\t1.5\t3\n")
    np.testing.assert_array_equal(read_grid(tmp_path / "a.txt").beat_numbers, [1, 2, 3])
    (tmp_path / "an.txt").write_text("0.5\t0.5\tbeat\n1.0\t1.0\tbeat\n")
    np.testing.assert_array_equal(read_grid(tmp_path / "an.txt").beat_numbers, [1, 2])
    # Sonic Visualiser CSV, with header, bar.beat labels
    (tmp_path / "s.csv").write_text('TIME,LABEL\n0.25,"1.1"\n0.75,"1.2"\n1.25,"2.1"\n')
    np.testing.assert_array_equal(read_grid(tmp_path / "s.csv").beat_numbers, [1, 2, 1])
    (tmp_path / "s2.csv").write_text("0.25,0,1\n0.75,0,2\n")
    np.testing.assert_array_equal(read_grid(tmp_path / "s2.csv").beat_numbers, [1, 2])


@pytest.mark.parametrize("text,line", [("0.5 1\nabc 2\n", 2), ("0.5 1\n0.4 2\n", 2), ("0.5 1\n1.0\n", 2),
                                       ("# c\n0.5 1\n1.0 0\n", 3), ("0.5 1\n1.0 1.5\n", 2), ("-1 1\n", 1)])
def test_bad_lines_name_the_line(tmp_path, text, line):
    p = tmp_path / "bad.beats"
    p.write_text(text)
    with pytest.raises(InvalidFileError, match=f"line {line}"):
        read_grid(p)


def test_bad_files(tmp_path):
    (tmp_path / "e.beats").write_text("# nothing\n")
    with pytest.raises(InvalidFileError, match="no beats"):
        read_grid(tmp_path / "e.beats")
    with pytest.raises(InvalidFileError, match="no such file"):
        read_grid(tmp_path / "missing.beats")
    (tmp_path / "b.beats").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(InvalidFileError):
        read_grid(tmp_path / "b.beats")
    with pytest.raises(InvalidFileError):
        read_grid(tmp_path)
