"""Stick-figure previews: video/GIF/PNG files, their timing and audio, layout, failures leave nothing."""

from __future__ import annotations

import subprocess
import sys

import av
import numpy as np
import pytest
from matplotlib import image as mpimg

from gpchoreo.show import preview
from gpchoreo.errors import GpchoreoError, ParameterError
from gpchoreo.show.labels import beat_labels
from gpchoreo.show.preview import render
from gpchoreo.show.sheet import plot_pose_strips
from gpchoreo.show.stick import LEFT_COLOR, RIGHT_COLOR, figure_spec

# A hand-made MMD-like figure: (name, parent, world rest position); Y up, the model faces -Z, left = +X.
BONES = [
    ("全ての親", -1, (0, 0, 0)), ("センター", 0, (0, 8, 0)), ("上半身", 1, (0, 11, 0)), ("首", 2, (0, 16, 0)),
    ("頭", 3, (0, 17, 0)), ("左肩", 2, (0.8, 15.6, 0)), ("左腕", 5, (1.8, 15.4, 0)),
    ("左ひじ", 6, (3.2, 12.8, 0)), ("左手首", 7, (4.4, 10.4, 0)), ("右肩", 2, (-0.8, 15.6, 0)),
    ("右腕", 9, (-1.8, 15.4, 0)), ("右ひじ", 10, (-3.2, 12.8, 0)), ("右手首", 11, (-4.4, 10.4, 0)),
    ("下半身", 1, (0, 11, 0)), ("左足", 13, (1, 10, 0)), ("左ひざ", 14, (1, 5.5, 0)),
    ("左足首", 15, (1, 1, 0.3)), ("左つま先", 16, (1, 0, -1.5)), ("右足", 13, (-1, 10, 0)),
    ("右ひざ", 18, (-1, 5.5, 0)), ("右足首", 19, (-1, 1, 0.3)), ("右つま先", 20, (-1, 0, -1.5)),
    ("左足ＩＫ", 0, (1, 1, 0.3)), ("右足ＩＫ", 0, (-1, 1, 0.3)),
]
NAMES = [b[0] for b in BONES]
PARENTS = np.array([b[1] for b in BONES])
REST = np.array([b[2] for b in BONES], dtype=float)
SONG = "songs/wavefile_short.mp3"


def dance(n=60, fps=30.0):
    """(n, n_bones, 3): the left hand waving above the head, a small bounce."""
    t = np.arange(n) / fps
    w = np.repeat(REST[None], n, axis=0)
    w[:, 8, 1] += 7 + np.sin(2 * np.pi * t)
    w[:, 7, 1] += 3
    w[:, :22, 1] += 0.3 * np.abs(np.sin(2 * np.pi * t))[:, None]
    return w


def probe(path):
    with av.open(str(path)) as c:
        out = {}
        for s in c.streams:
            frames = sum(1 for _ in c.decode(s)) if s.type == "video" else None
            c.seek(0)
            out[s.type] = dict(frames=frames, rate=s.average_rate if s.type == "video" else s.rate,
                               duration=float(s.duration * s.time_base) if s.duration else None)
        return out


def hex_rgb(h):
    return np.array([int(h[i:i + 2], 16) for i in (1, 3, 5)], dtype=float)


def test_spec_picks_body_bones_and_sides():
    spec = figure_spec(PARENTS, NAMES)
    drawn = {(NAMES[a], NAMES[b]) for a, b in spec.segments}
    assert ("頭", "首") in drawn and ("左ひざ", "左足") in drawn
    # No IK handles, no センター / 全ての親 lines; shoulders hang from the neck, not the waist.
    assert not any("ＩＫ" in a or "ＩＫ" in b or b in ("センター", "全ての親") for a, b in drawn)
    assert ("左肩", "首") in drawn
    sides = {NAMES[a]: s for (a, _), s in zip(spec.segments, spec.sides)}
    assert sides["左ひじ"] == 1 and sides["右ひじ"] == 2 and sides["頭"] == 0
    # Without names: sides from +X (left) / -X (right) of the root.
    spec2 = figure_spec(PARENTS, None, REST)
    s2 = {NAMES[a]: s for (a, _), s in zip(spec2.segments, spec2.sides)}
    assert s2["左手首"] == 1 and s2["右手首"] == 2 and s2["首"] == 0


def test_beat_labels_count_beats_and_bars():
    beats = np.arange(8) * 0.5 + 1.0          # 1.0 .. 4.5 s
    downbeats = beats[[1, 5]]                  # a one-beat pickup, then 4/4
    beat, bar, since, nb = beat_labels([0.5, 1.0, 1.6, 3.2, 3.6, 4.6], beats, downbeats)
    assert list(bar) == [0, 0, 1, 1, 2, 2]
    assert list(beat) == [0, 4, 1, 4, 1, 3]
    assert np.isinf(since[0]) and since[2] == pytest.approx(0.1)
    assert list(nb[2:]) == [4, 4, 4, 4]


def test_contact_sheet_shows_the_figure(tmp_path):
    out = tmp_path / "sheet.png"
    render(dance(), PARENTS, out, bone_names=NAMES, n_sheet_frames=1, views=("front",))
    img = mpimg.imread(out)[..., :3] * 255.0
    h, w = img.shape[:2]
    ink = np.abs(img - 255.0).sum(axis=-1) > 60
    # The figure stands on the floor line, head at the top: ink in the top third and on the floor.
    rows = np.flatnonzero(ink[:, w // 10: 9 * w // 10].any(axis=1))
    assert rows.size
    blue = np.linalg.norm(img - hex_rgb(LEFT_COLOR), axis=-1) < 40
    red = np.linalg.norm(img - hex_rgb(RIGHT_COLOR), axis=-1) < 40
    assert blue.sum() > 50 and red.sum() > 50
    by, bx = np.nonzero(blue)
    ry, rx = np.nonzero(red)
    # MMD front view: the model's left (blue, raised hand) is on the viewer's right.
    assert bx.mean() > rx.mean()
    # The raised left hand reaches higher (smaller row) than anything red.
    assert by.min() < ry.min()
    head_row = by.min()
    assert head_row < h * 0.5


def test_sheet_frames_and_labels(tmp_path):
    out = tmp_path / "sheet.png"
    render(dance(90), PARENTS, out, bone_names=NAMES, n_sheet_frames=6, title="six",
           beat_times=np.arange(0, 3, 0.5), downbeat_times=[0.0, 2.0])
    img = mpimg.imread(out)
    assert img.shape[1] > img.shape[0]  # a grid wider than tall


def test_mp4_with_audio(tmp_path, data_dir):
    out = tmp_path / "clip.mp4"
    n = 45
    render(dance(n), PARENTS, out, fps=30.0, bone_names=NAMES, audio_path=data_dir / SONG, audio_offset=-0.5,
           beat_times=np.arange(0, 2, 0.5), downbeat_times=[0.0], size=(320, 180), quiet=True)
    info = probe(out)
    assert info["video"]["frames"] == n
    assert float(info["video"]["rate"]) == pytest.approx(30.0)
    assert "audio" in info
    assert info["audio"]["duration"] == pytest.approx(n / 30.0, abs=0.06)
    assert not [p for p in tmp_path.iterdir() if p.name != "clip.mp4"]  # no temp file left


def _audio_rms(path, fps=30.0):
    """Per-video-frame RMS of the muxed audio track, shape (n,)."""
    with av.open(str(path)) as c:
        chunks = [f.to_ndarray().mean(axis=0) if f.to_ndarray().ndim > 1 else f.to_ndarray()
                  for f in c.decode(audio=0)]
        sr = c.streams.audio[0].rate
    y = np.concatenate([np.asarray(ch, dtype=float).reshape(-1) for ch in chunks])
    hop = int(sr / fps)
    n = len(y) // hop
    return np.sqrt((y[:n * hop].reshape(n, hop) ** 2).mean(axis=1))


@pytest.mark.parametrize("offset", [-0.5, 0.5])
def test_audio_lines_up_with_frames(tmp_path, offset):
    """Frame 0 plays audio time ``offset``: a tone that starts at audio time 0.5 s is heard at the right frame."""
    import soundfile as sf

    sr = 22050
    t = np.arange(int(sr * 3.0)) / sr
    tone = np.where(t >= 0.5, 0.5 * np.sin(2 * np.pi * 440 * t), 0.0).astype(np.float32)
    song = tmp_path / "tone.wav"
    sf.write(song, tone, sr)
    out = tmp_path / "a.mp4"
    render(dance(60), PARENTS, out, bone_names=NAMES, audio_path=song, audio_offset=offset, size=(160, 90),
           quiet=True)
    rms = _audio_rms(out)
    onset = int(np.flatnonzero(rms > 0.1)[0])
    expect = round((0.5 - offset) * 30)  # the tone starts at audio 0.5 s = video (0.5 - offset) s
    assert abs(onset - expect) <= 2, (onset, expect)


def test_mp4_lower_fps_and_clip(tmp_path):
    out = tmp_path / "clip.mp4"
    render(dance(90), PARENTS, out, bone_names=NAMES, size=(321, 181), out_fps=15, start=1.0, end=2.0,
           quiet=True)
    info = probe(out)
    assert info["video"]["frames"] == 15
    assert float(info["video"]["rate"]) == pytest.approx(15.0)
    assert "audio" not in info
    with av.open(str(out)) as c:
        s = c.streams.video[0]
        assert (s.width, s.height) == (320, 180)  # rounded to even for H.264


def test_gif(tmp_path):
    out = tmp_path / "clip.gif"
    render(dance(20), PARENTS, out, bone_names=NAMES, size=(200, 120), out_fps=10, quiet=True)
    assert out.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    with av.open(str(out)) as c:
        assert sum(1 for _ in c.decode(video=0)) == 6


def test_bad_inputs_leave_nothing(tmp_path, data_dir):
    w = dance(10)
    with pytest.raises(ParameterError, match="unsupported output"):
        render(w, PARENTS, tmp_path / "x.avi", bone_names=NAMES)
    with pytest.raises(ParameterError):
        render(w, PARENTS, tmp_path / "missing" / "x.mp4", bone_names=NAMES)
    with pytest.raises(GpchoreoError, match="audio"):
        render(w, PARENTS, tmp_path / "x.mp4", audio_path=tmp_path / "nope.mp3")
    with pytest.raises(ParameterError):
        render(w[:, :5], PARENTS, tmp_path / "x.png")
    with pytest.raises(ParameterError):
        render(w, PARENTS, tmp_path / "x.png", start=5.0)
    # ffmpeg failing mid-way (audio that is not audio) removes the temp file.
    junk = tmp_path / "junk.mp3"
    junk.write_bytes(b"not audio at all" * 10)
    with pytest.raises(GpchoreoError, match="ffmpeg"):
        render(w, PARENTS, tmp_path / "x.mp4", bone_names=NAMES, audio_path=junk, size=(128, 72), quiet=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["junk.mp3"]


def test_pose_strips_layout(tmp_path):
    out = tmp_path / "strips.png"
    w = dance(64)
    rows = [w[::8], w[4::8], w[2::16]]  # 8, 8 and 4 phases
    plot_pose_strips(rows, PARENTS, out, row_labels=["c0", "c1", "c2"], title="clusters", bone_names=NAMES)
    img = mpimg.imread(out)[..., :3] * 255.0
    h, wd = img.shape[:2]
    assert wd > h  # eight phases across, three rows down
    blue = np.linalg.norm(img - hex_rgb(LEFT_COLOR), axis=-1) < 40
    # Blue ink in every row band; the third row (4 phases) leaves its right half empty.
    ys, xs = np.nonzero(blue)
    rows_y = np.sort(ys)
    assert rows_y.size > 100
    third = ys > h * 0.70
    assert third.any() and xs[third].max() < wd * 0.62
    with pytest.raises(ParameterError):
        plot_pose_strips(rows, PARENTS, tmp_path / "s.jpg")
    with pytest.raises(ParameterError):
        plot_pose_strips([w[:2, :5]], PARENTS, tmp_path / "s.png")


def test_cli_bad_input(tmp_path, data_dir):
    vmd = data_dir / "dances" / "wavefile" / "wavefile_v2.vmd"
    cases = [
        [str(tmp_path / "missing.vmd"), "-o", str(tmp_path / "a.mp4")],
        [str(vmd), "-o", str(tmp_path / "a.mov")],
        [str(vmd), "-o", str(tmp_path / "nodir" / "a.mp4")],
        [str(vmd), "--audio", str(tmp_path / "none.mp3"), "-o", str(tmp_path / "a.mp4")],
    ]
    for argv in cases:
        r = subprocess.run([sys.executable, "-m", "gpchoreo", "preview", *argv], capture_output=True, text=True)
        assert r.returncode == 2, (argv, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_cli_real_dance_sheet(tmp_path, data_dir):
    """The real WAVEFILE dance on the standard skeleton, clipped, with a fixed beat grid."""
    vmd = data_dir / "dances" / "wavefile" / "wavefile_v2.vmd"
    out = tmp_path / "s.png"
    from gpchoreo.cli import main

    rc = main(["-q", "preview", str(vmd), "--start", "10", "--end", "12", "--bpm", "150",
               "--audio-start-frame", "160", "--frames", "4", "-o", str(out)])
    assert rc == 0 and out.stat().st_size > 1000
    assert preview.output_kind(out) == "png"


def test_first_frame_keeps_the_motion_timeline(tmp_path):
    """A caller passing motion frames 60.. asks for seconds 2.5-3.0 of the motion: 15 frames."""
    out = tmp_path / "c.mp4"
    render(dance(30), PARENTS, out, bone_names=NAMES, first_frame=60, start=2.5, end=3.0, size=(160, 90),
           quiet=True)
    assert probe(out)["video"]["frames"] == 15
    with pytest.raises(ParameterError):
        render(dance(30), PARENTS, tmp_path / "d.mp4", first_frame=60, start=3.5)


def test_dance_preview_of_a_rest_motion(tmp_path):
    """The standard skeleton at rest, through forward kinematics: upright, the left side on the viewer's right."""
    from gpchoreo.body.motion import Motion
    from gpchoreo.show.preview import render_dance_preview
    from gpchoreo.body.skeleton import standard_skeleton

    sk = standard_skeleton()
    out = tmp_path / "rest.png"
    render_dance_preview(Motion.rest(sk.names, 5), out, n_sheet_frames=1, views=("front",))
    img = mpimg.imread(out)[..., :3] * 255.0
    blue = np.linalg.norm(img - hex_rgb(LEFT_COLOR), axis=-1) < 40
    red = np.linalg.norm(img - hex_rgb(RIGHT_COLOR), axis=-1) < 40
    head = np.all(np.abs(img - 244.0) < 1.5, axis=-1)  # the head's fill colour #f4f4f4
    (by, bx), (ry, rx), (hy, hx) = np.nonzero(blue), np.nonzero(red), np.nonzero(head)
    assert bx.mean() > rx.mean()
    assert abs(by.mean() - ry.mean()) < 3  # symmetric rest pose
    # The head sits above the shoulders, between the two sides.
    assert hy.size > 30 and hy.max() < min(by.min(), ry.min())
    assert rx.mean() < hx.mean() < bx.mean()
