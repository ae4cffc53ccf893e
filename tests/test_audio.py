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
