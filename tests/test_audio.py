"""Audio decoding: every format, bounded reads, and clear errors."""

from __future__ import annotations

import numpy as np
import pytest
import soundfile as sf

from gpchoreo.errors import InvalidFileError
from gpchoreo.io.audio import load_audio

SR_IN = 44100


def _tone(seconds=1.0, sr=SR_IN):
    t = np.arange(int(seconds * sr)) / sr
    left = 0.5 * np.sin(2 * np.pi * 440 * t)
    return np.stack([left, 0.5 * left], axis=1).astype(np.float32)  # stereo, right at half level


@pytest.mark.parametrize("ext,fmt,sub", [("wav", "WAV", "PCM_16"), ("flac", "FLAC", "PCM_16"),
                                         ("ogg", "OGG", "VORBIS")])
def test_soundfile_formats(tmp_path, ext, fmt, sub):
    p = tmp_path / f"tone.{ext}"
    sf.write(p, _tone(), SR_IN, format=fmt, subtype=sub)
    y, sr = load_audio(p)
    assert sr == 22050 and y.dtype == np.float32 and y.ndim == 1
    assert abs(y.shape[0] - 22050) <= 64
    # mono mix of 0.5 and 0.25 amplitude channels -> 0.375 peak, 440 Hz
    assert np.abs(y[1000:-1000]).max() == pytest.approx(0.375, abs=0.02)
    spec = np.abs(np.fft.rfft(y[:16384]))
    assert np.argmax(spec) * 22050 / 16384 == pytest.approx(440, abs=3)
    y2, _ = load_audio(p, mono=False, max_duration=0.5)
    assert y2.shape == (11025, 2)


def test_mp3_real_song_matches_librosa(data_dir):
    import librosa

    p = data_dir / "songs/wavefile_short.mp3"
    y, sr = load_audio(p, max_duration=5.0)
    assert y.shape == (5 * 22050,)
    ref, _ = librosa.load(p, sr=22050, duration=5.0)
    # different decoders/resamplers: compare loudness envelopes, not samples
    e1 = np.sqrt(np.mean(y[: 5 * 22050 // 512 * 512].reshape(-1, 512) ** 2, axis=1))
    e2 = np.sqrt(np.mean(ref[: 5 * 22050 // 512 * 512].reshape(-1, 512) ** 2, axis=1))
    assert np.corrcoef(e1, e2)[0, 1] > 0.95


def test_m4a_made_with_pyav(tmp_path):
    av = pytest.importorskip("av")
    p = tmp_path / "tone.m4a"
    try:
        with av.open(str(p), "w") as out:
            st = out.add_stream("aac", rate=SR_IN)
            x = _tone(1.0)
            frame = av.AudioFrame.from_ndarray(np.ascontiguousarray(x.T), format="fltp", layout="stereo")
            frame.sample_rate = SR_IN
            for pkt in st.encode(frame):
                out.mux(pkt)
            for pkt in st.encode(None):
                out.mux(pkt)
    except Exception as exc:  # no AAC encoder in this FFmpeg build
        pytest.skip(f"cannot encode AAC here: {exc}")
    y, sr = load_audio(p)
    assert abs(y.shape[0] / sr - 1.0) < 0.1
    spec = np.abs(np.fft.rfft(y[2048:2048 + 16384]))
    assert np.argmax(spec) * sr / 16384 == pytest.approx(440, abs=3)


def test_bad_files(tmp_path):
    (tmp_path / "empty.wav").write_bytes(b"")
    with pytest.raises(InvalidFileError, match="empty"):
        load_audio(tmp_path / "empty.wav")
    (tmp_path / "junk.mp3").write_bytes(np.random.default_rng(0).bytes(5000))
    with pytest.raises(InvalidFileError):
        load_audio(tmp_path / "junk.mp3")
    (tmp_path / "junk.wav").write_bytes(b"RIFF" + bytes(100))
    with pytest.raises(InvalidFileError):
        load_audio(tmp_path / "junk.wav")
    (tmp_path / "text.m4a").write_text("not audio at all\n" * 20)
    with pytest.raises(InvalidFileError):
        load_audio(tmp_path / "text.m4a")
    with pytest.raises(InvalidFileError, match="no such file"):
        load_audio(tmp_path / "missing.flac")
    with pytest.raises(InvalidFileError, match="directory"):
        load_audio(tmp_path)


def test_truncated_wav_and_no_samples(tmp_path):
    p = tmp_path / "t.wav"
    sf.write(p, _tone(0.5), SR_IN)
    data = p.read_bytes()
    (tmp_path / "cut.wav").write_bytes(data[: len(data) // 2])
    y, _ = load_audio(tmp_path / "cut.wav")  # a cut wav still holds its first half: a defined result
    assert 0 < y.shape[0] <= 0.5 * 22050
    (tmp_path / "hdr.wav").write_bytes(data[:44])
    with pytest.raises(InvalidFileError):
        load_audio(tmp_path / "hdr.wav")


def _encode_av(path, x, sr, codec):
    """Encode stereo float32 ``x`` (n, 2) with PyAV's encoder ``codec`` (skip the test if it is missing)."""
    av = pytest.importorskip("av")
    try:
        av.codec.Codec(codec, "w")
    except Exception:
        pytest.skip(f"no {codec} encoder in this FFmpeg build")
    with av.open(str(path), "w") as out:
        st = out.add_stream(codec, rate=sr, layout="stereo")
        st.bit_rate = 128000
        step = 10 * sr
        for a in range(0, x.shape[0], step):
            fr = av.AudioFrame.from_ndarray(np.ascontiguousarray(x[a:a + step].T), format="fltp", layout="stereo")
            fr.sample_rate = sr
            fr.pts = a
            for pkt in st.encode(fr):
                out.mux(pkt)
        for pkt in st.encode(None):
            out.mux(pkt)


def _envelope(y, hop=512):
    n = y.shape[0] // hop * hop
    return np.sqrt(np.mean(y[:n].reshape(-1, hop) ** 2, axis=1))


def test_aac_of_a_real_clip_decodes_like_the_source(tmp_path, data_dir):
    """A real song excerpt through PyAV's AAC encoder: same length, same loudness envelope, same beats."""
    from gpchoreo.music.tracking import track_beats

    src = data_dir / "beats/gtzan/country.00000.wav"
    x, sr = load_audio(src, sr=SR_IN, mono=False, max_duration=12.0)
    x = x.reshape(x.shape[0], -1)
    x = np.repeat(x[:, :1], 2, axis=1) if x.shape[1] == 1 else x[:, :2]  # GTZAN is mono
    p = tmp_path / "clip.m4a"
    _encode_av(p, x.astype(np.float32), SR_IN, "aac")
    y, sr2 = load_audio(p)
    ref, _ = load_audio(src, max_duration=12.0)
    assert sr2 == 22050 and abs(y.shape[0] - ref.shape[0]) < 0.05 * sr2  # encoder priming/padding only
    e1, e2 = _envelope(y), _envelope(ref)
    n = min(e1.size, e2.size)
    # AAC's priming delay is ~1024 samples at 44.1 kHz: allow a lag of a few envelope frames
    best = max(np.corrcoef(e1[lag:n], e2[:n - lag])[0, 1] for lag in range(0, 4))
    assert best > 0.95
    g, g_ref = track_beats(y, sr2), track_beats(ref, 22050)
    assert g.tempo == pytest.approx(g_ref.tempo, rel=0.02)


@pytest.mark.parametrize("ext", ["wav", "flac", "ogg", "mp3", "m4a"])
def test_corrupt_file_of_each_format(tmp_path, ext):
    """Real files of each format, damaged: refused with one line naming the file, or a defined result."""
    x = _tone(2.0)
    p = tmp_path / f"good.{ext}"
    if ext in ("wav", "flac", "ogg"):
        sf.write(p, x, SR_IN, format={"wav": "WAV", "flac": "FLAC", "ogg": "OGG"}[ext])
    else:
        _encode_av(p, x, SR_IN, {"mp3": "libmp3lame", "m4a": "aac"}[ext])
    good = p.read_bytes()
    assert load_audio(p)[0].shape[0] > 0
    rng = np.random.default_rng(3)

    def damaged(name, data):
        q = tmp_path / f"{name}.{ext}"
        q.write_bytes(bytes(data))
        return q

    # every byte garbage (same length, the right extension): refused
    with pytest.raises(InvalidFileError) as exc:
        load_audio(damaged("garbage", rng.bytes(len(good))))
    assert f"garbage.{ext}" in str(exc.value) and "\n" not in str(exc.value)
    # the header smashed, or the file cut in half: FFmpeg may re-synchronise on the frames that are left
    # (flac, mp3 do); then the samples are part of the song, never more, never NaN
    head = bytearray(good)
    head[:1024] = rng.bytes(1024)
    for q in (damaged("header", head), damaged("cut", good[: len(good) // 2])):
        try:
            y, _ = load_audio(q)
        except InvalidFileError as e:
            assert q.name in str(e) and "\n" not in str(e)
        else:
            assert 0 < y.shape[0] <= 2.1 * 22050 and np.all(np.isfinite(y)) and np.abs(y).max() < 1.0
