"""The training set's labels: the grid a MIDI file defines, and the grid of a composed song (issue 21)."""

import sys
from pathlib import Path

import numpy as np
import pytest

mido = pytest.importorskip("mido")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import beat_arrange  # noqa: E402

GROOVE = Path(__file__).resolve().parents[2] / "shared" / "data" / "midi" / "groove"


def _file(events, tpb=480):
    """A one-track MIDI file from (tick, message) pairs."""
    mid = mido.MidiFile(ticks_per_beat=tpb)
    tr = mido.MidiTrack()
    last = 0
    for t, m in sorted(events, key=lambda e: e[0]):
        tr.append(m.copy(time=t - last))
        last = t
    mid.tracks.append(tr)
    return mid


def test_grid_follows_tempo_changes_and_meter_changes():
    tpb = 480
    ev = [(0, mido.MetaMessage("set_tempo", tempo=500000)),                    # 120 BPM
          (0, mido.MetaMessage("time_signature", numerator=4, denominator=4)),
          (8 * tpb, mido.MetaMessage("set_tempo", tempo=1000000)),             # 60 BPM from beat 8
          (8 * tpb, mido.MetaMessage("time_signature", numerator=3, denominator=4)),
          (14 * tpb, mido.MetaMessage("time_signature", numerator=6, denominator=8)),
          (14 * tpb + 6 * tpb, mido.Message("note_on", note=60, velocity=90))]
    times, nums = beat_arrange.midi_grid(_file(ev, tpb))
    # 8 beats at 0.5 s, 6 at 1 s (two 3/4 bars), then 6/8: a beat is a dotted quarter (1.5 s)
    expect = np.concatenate([np.arange(8) * 0.5, 4 + np.arange(6) * 1.0, 10 + np.arange(5) * 1.5])
    np.testing.assert_allclose(times, expect)
    np.testing.assert_array_equal(nums, [1, 2, 3, 4] * 2 + [1, 2, 3] * 2 + [1, 2, 1, 2, 1])
    t2, _ = beat_arrange.midi_grid(_file(ev, tpb), end_seconds=12.0)
    assert t2[-1] == 11.5


def test_a_file_without_signature_is_four_four_at_120():
    times, nums = beat_arrange.midi_grid(_file([(4 * 480 * 2, mido.Message("note_on", note=60, velocity=1))]))
    np.testing.assert_allclose(times, np.arange(9) * 0.5)
    assert list(nums[:5]) == [1, 2, 3, 4, 1]


@pytest.mark.skipif(not (GROOVE / "info.csv").exists(), reason="the Groove MIDI files are in ../shared")
@pytest.mark.parametrize("seed", range(6))
def test_composed_songs_have_the_grid_they_were_composed_on(seed):
    import csv

    rows = [r for r in csv.DictReader(open(GROOVE / "info.csv")) if r["time_signature"] == "4-4"][:60]
    grooves = beat_arrange.Grooves([GROOVE / r["midi_filename"] for r in rows])
    beats = [i for i, r in enumerate(rows) if r["beat_type"] == "beat"]
    fills = [i for i, r in enumerate(rows) if r["beat_type"] == "fill"]
    mid, desc = beat_arrange.compose(np.random.default_rng(seed), grooves, beats, fills, max_seconds=90)
    times, nums = beat_arrange.midi_grid(mid)
    per_bar = 2 if desc["meter"] == "6/8" else int(desc["meter"][0])
    bars = np.split(nums, np.flatnonzero(nums == 1)[1:])
    # every bar is numbered from 1 and whole (2-beat bars are the inserted ones) but the last, which may
    # be cut where the music stops
    assert all(list(b) == list(range(1, len(b) + 1)) for b in bars)
    assert all(len(b) in (per_bar, 2) for b in bars[:-1]) and len(bars[-1]) <= per_bar
    assert len(bars) > 8
    # the beat periods are the composer's tempi: between 0.55x the slowest and 1.25x the fastest allowed
    lo, hi = (45, 110) if desc["meter"] == "6/8" else (60, 200)
    bpm = 60 / np.diff(times)
    assert bpm.min() > 0.5 * lo and bpm.max() < 1.3 * hi
    assert abs(np.median(bpm) - desc["bpm"]) < 0.2 * desc["bpm"]
    # the composed parts start on the grid's subdivisions, up to the humanising jitter and the swing
    tpb = mid.ticks_per_beat
    sub = 3 if desc["meter"] == "6/8" else 2
    step = tpb * (1.5 if desc["meter"] == "6/8" else 1.0) / sub
    onsets = []
    for tr in mid.tracks[1:]:
        t = 0
        for m in tr:
            t += m.time
            if m.type == "note_on" and m.velocity > 0 and m.channel != 9:
                onsets.append(t)
    onsets = np.array(onsets, dtype=float)
    on_beat = np.abs(onsets / (sub * step) - np.round(onsets / (sub * step))) * (sub * step) < 0.1 * tpb
    assert onsets.size > 20 and on_beat.mean() > 0.3


@pytest.mark.skipif(not (GROOVE / "info.csv").exists(), reason="the Groove MIDI files are in ../shared")
def test_styled_songs_mark_beat_one_by_their_bass_and_chords():
    import csv

    import beat_styles

    rows = [r for r in csv.DictReader(open(GROOVE / "info.csv")) if r["time_signature"] == "4-4"][:80]
    grooves = beat_arrange.Grooves([GROOVE / r["midi_filename"] for r in rows])
    index = {}
    for i, r in enumerate(rows):
        if r["beat_type"] == "beat":
            index.setdefault(r["style"].split("/")[0], []).append(i)
    fills = [i for i, r in enumerate(rows) if r["beat_type"] == "fill"]
    for k, style in enumerate(sorted(beat_styles.STYLES)):
        st = beat_styles.STYLES[style]
        mid, desc = beat_styles.compose_styled(np.random.default_rng(k), grooves, index, fills, 120.0, style)
        times, nums = beat_arrange.midi_grid(mid)
        bars = np.split(nums, np.flatnonzero(nums == 1)[1:])
        assert all(len(b) in (st["meter"], 2) for b in bars[:-1]), style
        lo, hi = st["bpm"]
        assert 0.5 * lo < np.median(60 / np.diff(times)) < 1.1 * hi, style
        # the bass (channel 0) starts a note on beat 1 of most bars (breaks and stop bars aside), and more
        # often there than on the other beats
        tpb = mid.ticks_per_beat * (1.5 if st.get("compound") else 1.0)
        bass, t = [], 0
        for m in mid.tracks[1]:
            t += m.time
            if m.type == "note_on" and m.velocity > 0 and m.channel == 0:
                bass.append(t / tpb)
        beat_of = np.round(np.array(bass)).astype(int)
        near = np.abs(np.array(bass) - beat_of) < 0.1
        ones = np.isin(beat_of[near], np.flatnonzero(nums == 1))
        assert ones.sum() > 0.5 * np.sum(nums == 1), style
        assert ones.mean() > 1.0 / st["meter"], style
