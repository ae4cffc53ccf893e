"""Decode song audio to mono float32 samples at a fixed rate, with bounded memory.

wav / flac / ogg (and aiff) go through soundfile (libsndfile); everything else (mp3, m4a/aac, opus, ...)
through PyAV (FFmpeg). Both stream: the file is read block by block and each block is mixed down and
resampled before the next is read, so only the output (4 bytes per output sample: ~320 MB for an hour at
22050 Hz) is held, never a full-rate multi-channel copy.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import InvalidFileError, ParameterError

SOUNDFILE_EXTS = {".wav", ".wave", ".flac", ".ogg", ".oga", ".aif", ".aiff"}
_BLOCK = 1 << 16  # input frames per block
#: Sample rates a song may have, in Hz: telephone quality to the highest studio rate. A header outside this
#: is forged or broken (a 1 Hz WAV "holds" 12 hours in 88 KB, and resampling it would fill the memory).
MIN_RATE, MAX_RATE = 8000, 384000
#: The longest song, in seconds (4 hours: ~1.3 GB of samples at 22050 Hz).
MAX_SONG_SECONDS = 4 * 3600.0


class _Collector:
    """Writes float32 output blocks into one buffer, stopping at an optional sample limit.

    The buffer is sized from the file's announced length (plus a margin) so that the decoded song is held
    once: collecting blocks in a list and concatenating at the end would need twice the output's memory
    (~640 MB for an hour). When the announced length is missing or wrong the buffer grows by half.
    """

    def __init__(self, limit: int | None, expected: int | None = None, channels: int = 1):
        self.n = 0
        self.limit = limit
        self._tail = () if channels == 1 else (channels,)
        # a header may promise anything: trust it up to the song limit at 48 kHz, grow beyond
        size = min(expected, int(MAX_SONG_SECONDS) * 48000) if expected and expected > 0 else 1 << 20
        size = int(size * 1.01) + 8192  # resampler/decoder delay and rounding
        if limit is not None:
            size = min(size, limit)
        self.buf = None
        self._size = max(1, size)

    @property
    def full(self) -> bool:
        return self.limit is not None and self.n >= self.limit

    def _shape(self, n: int):
        return (n,) + self._tail


    def add(self, x: np.ndarray) -> None:
        if x.shape[0] == 0:
            return
        if self.limit is not None:
            x = x[: max(0, self.limit - self.n)]
        if self.buf is None:
            self._tail = tuple(x.shape[1:])  # () for mono, (channels,) otherwise
            self.buf = np.empty(self._shape(self._size), dtype=np.float32)
        end = self.n + x.shape[0]
        if end > self.buf.shape[0]:
            grown = np.empty(self._shape(max(end, int(self.buf.shape[0] * 1.5))), dtype=np.float32)
            grown[: self.n] = self.buf[: self.n]
            self.buf = grown
        self.buf[self.n:end] = x
        self.n = end

    def result(self, channels: int) -> np.ndarray:
        if self.buf is None:
            return np.zeros((0,) if channels == 1 else (0, channels), dtype=np.float32)
        out, self.buf = self.buf, None
        if out.shape[0] - self.n > (1 << 16) + out.shape[0] // 50:
            return out[: self.n].copy()  # far over-allocated (a wrong length in the header): give it back
        return out[: self.n]  # the untouched tail was never paged in


def _check_path(path: str) -> None:
    from .paths import check_name_length

    check_name_length(path)
    if os.path.isdir(path):
        raise InvalidFileError(path, "is a directory, not an audio file")
    if not os.path.exists(path):
        raise InvalidFileError(path, "no such file")
    if not os.access(path, os.R_OK):
        raise InvalidFileError(path, "permission denied")
    if os.path.getsize(path) == 0:
        raise InvalidFileError(path, "empty file (0 bytes)")


def _check_header(path: str, rate: float | None, seconds: float | None) -> None:
    """InvalidFileError for a sample rate outside :data:`MIN_RATE`..:data:`MAX_RATE` or a claimed length
    past :data:`MAX_SONG_SECONDS`: checked from the header, before anything is decoded."""
    if rate is not None and not MIN_RATE <= rate <= MAX_RATE:
        raise InvalidFileError(path, f"sample rate {rate:.0f} Hz in its header is outside "
                                     f"{MIN_RATE // 1000}-{MAX_RATE // 1000} kHz (a broken or forged header)")
    if seconds is not None and seconds > MAX_SONG_SECONDS:
        raise InvalidFileError(path, f"its header claims {seconds / 3600:.1f} hours of audio; songs up to "
                                     f"{MAX_SONG_SECONDS / 3600:g} hours are read")


def _load_soundfile(path: str, sr: int, mono: bool, limit: int | None) -> np.ndarray:
    import soundfile as sf
    import soxr

    with sf.SoundFile(path) as f:
        in_sr = int(f.samplerate)
        channels = int(f.channels)
        _check_header(path, in_sr, f.frames / in_sr if in_sr > 0 else None)
        out_ch = 1 if mono else channels
        coll = _Collector(limit, expected=int(np.ceil(f.frames * sr / in_sr)), channels=out_ch)
        stream = None if in_sr == sr else soxr.ResampleStream(in_sr, sr, out_ch, dtype="float32")
        got = 0
        while not coll.full:
            block = f.read(_BLOCK, dtype="float32", always_2d=True)
            got += block.shape[0]
            last = block.shape[0] < _BLOCK
            x = block.mean(axis=1, dtype=np.float32) if mono else block
            if stream is not None:
                x = stream.resample_chunk(x, last=last)
            coll.add(x)
            if last:
                break
        frame_bytes = channels * _bytes_per_sample(f.subtype)
    claimed = _wav_data_bytes(path) if frame_bytes else None   # compressed WAVs: no byte count to check
    if not coll.full and claimed is not None and got < claimed / frame_bytes - in_sr // 10:
        # a cut-off download: dance what is there, but say that the file is shorter than it claims
        from .progress import warn
        warn(f"{path}: truncated? its header promises {claimed / frame_bytes / in_sr:.1f} s of audio, "
             f"the file holds {got / in_sr:.1f} s")
    return coll.result(out_ch)


def _bytes_per_sample(subtype: str) -> int:
    """Bytes per sample of a PCM/float soundfile subtype (0 when not a fixed-size one)."""
    return {"PCM_U8": 1, "PCM_S8": 1, "PCM_16": 2, "PCM_24": 3, "PCM_32": 4, "FLOAT": 4,
            "DOUBLE": 8, "ULAW": 1, "ALAW": 1}.get(subtype, 0)


def _wav_header(path: str) -> tuple[int | None, int | None]:
    """The sample rate (fmt chunk) and the data chunk's size a RIFF/WAVE file's header gives (None for
    what is missing, unset or not a WAV).

    libsndfile trusts the file's length over the header, so a truncated download reads without a word;
    the header still says how much there should have been. And libsndfile refuses a rate over 2**31 Hz
    with only "SF_INFO struct incomplete": the rate is checked here first.
    """
    import struct

    with open(path, "rb") as f:
        head = f.read(1 << 16)
    if head[:4] != b"RIFF" or head[8:12] != b"WAVE":
        return None, None
    rate = None
    pos = 12
    while pos + 8 <= len(head):
        cid, size = head[pos:pos + 4], struct.unpack("<I", head[pos + 4:pos + 8])[0]
        if cid == b"fmt " and pos + 16 <= len(head):
            rate = struct.unpack("<I", head[pos + 12:pos + 16])[0]
        if cid == b"data":
            return rate, None if size in (0, 0xFFFFFFFF) else size  # streamed WAVs leave it unset
        pos += 8 + size + (size & 1)
    return rate, None


def _wav_data_bytes(path: str) -> int | None:
    """The size a RIFF/WAVE file's header gives its data chunk, or None (not a WAV, or unknown)."""
    return _wav_header(path)[1]


def _load_av(path: str, sr: int, mono: bool, limit: int | None) -> np.ndarray:
    import av

    try:
        container = av.open(path, metadata_errors="ignore")
    except av.error.FFmpegError as exc:
        raise InvalidFileError(path, f"cannot decode: {exc.strerror or exc}") from None
    try:
        streams = [s for s in container.streams if s.type == "audio"]
        if not streams:
            raise InvalidFileError(path, "no audio stream in file")
        stream = streams[0]
        if stream.codec_context is None:
            raise InvalidFileError(path, "no decoder for this file's audio codec")
        seconds = None
        if stream.duration is not None and stream.time_base is not None:
            seconds = float(stream.duration * stream.time_base)
        elif container.duration is not None:
            seconds = container.duration / 1e6  # microseconds
        _check_header(path, stream.codec_context.sample_rate or None, seconds)
        expected = None if seconds is None else int(seconds * sr)
        coll = _Collector(limit, expected=expected, channels=1 if mono else 2)
        # keep the source layout and mix down here: FFmpeg's stereo->mono downmix scales by 1/sqrt(2),
        # which would make the level depend on the decoder; the mean matches the soundfile path
        resampler = av.AudioResampler(format="flt", layout=None, rate=sr)

        def push(frames):
            for fr in frames:
                ch = len(fr.layout.channels) or 1
                a = fr.to_ndarray().reshape(-1, ch)  # packed flt: (1, n * channels)
                coll.add(a.mean(axis=1, dtype=np.float32) if mono else a)

        n_errors = 0
        try:
            for packet in container.demux(stream):
                try:
                    frames = packet.decode()
                except av.error.InvalidDataError:
                    # one bad packet in a long mp3 is common; a file of nothing but bad packets is not
                    n_errors += 1
                    if n_errors > 50 and coll.n == 0:
                        raise
                    continue
                for frame in frames:
                    push(resampler.resample(frame))
                if coll.full:
                    break
            if not coll.full:
                push(resampler.resample(None))
        except av.error.FFmpegError as exc:
            raise InvalidFileError(path, f"cannot decode audio: {exc.strerror or exc}") from None
        return coll.result(1 if mono else 2)
    finally:
        container.close()


def load_audio(path, sr: int = 22050, mono: bool = True, max_duration: float | None = None):
    """Decode an audio file.

    Parameters
    ----------
    path : str or PathLike
        wav, flac, ogg, aiff (soundfile) or mp3, m4a/aac and anything else FFmpeg reads (PyAV).
    sr : int
        Output sample rate in Hz.
    mono : bool
        Mix the channels down to one.
    max_duration : float, optional
        Stop after this many seconds of output.

    Returns
    -------
    samples : ndarray of float32, shape (n,) if mono else (n, channels)
        Samples in [-1, 1].
    sr : int
        The output sample rate.

    Raises
    ------
    InvalidFileError
        Missing, empty, corrupt or undecodable file, no audio stream, no samples.
    """
    path = os.fspath(path)
    sr = int(sr)
    if sr <= 0:
        raise ParameterError(f"sample rate must be positive, got {sr}")
    if max_duration is not None and not max_duration > 0:
        raise ParameterError(f"max_duration must be positive, got {max_duration}")
    # a header that lies about the length is still stopped at the song limit: memory stays bounded
    longest = int(MAX_SONG_SECONDS * sr) + sr
    limit = longest if max_duration is None else min(longest, int(round(max_duration * sr)))
    _check_path(path)
    ext = Path(path).suffix.lower()
    _check_header(path, _wav_header(path)[0], None)
    samples = None
    first_error = None
    if ext in SOUNDFILE_EXTS:
        try:
            samples = _load_soundfile(path, sr, mono, limit)
        except (RuntimeError, OSError, ValueError) as exc:
            # libsndfile lacks some codecs (e.g. ogg opus on old builds, wav with mp3 inside): try FFmpeg
            first_error = exc
    if samples is None:
        try:
            samples = _load_av(path, sr, mono, limit)
        except InvalidFileError as exc:
            if first_error is not None:
                raise InvalidFileError(path, f"cannot decode: {first_error}") from None
            raise exc from None
    if samples.shape[0] == 0:
        raise InvalidFileError(path, "no audio samples in file")
    if samples.shape[0] >= longest:
        raise InvalidFileError(path, f"longer than {MAX_SONG_SECONDS / 3600:g} hours; songs up to that are read")
    if not np.all(np.isfinite(samples)):
        raise InvalidFileError(path, "audio contains NaN or infinite samples")
    return samples, sr


def load_audio_channels(path, sr: int = 22050, max_duration: float | None = None):
    """A song decoded once for both its uses: mixed down exactly as ``load_audio(path, sr)`` gives it, and with
    its channels (the face finds the voice in the centre of a stereo mix).

    FFmpeg-decoded files (mp3, m4a, ...) and files already at ``sr`` are mixed down from the channels, which is
    what :func:`load_audio` does itself for them; a soundfile-decoded file at another rate is mixed down before
    resampling there, so it is decoded twice to give the same bytes.

    Returns
    -------
    mono : ndarray of float32, shape (n,)
    channels : ndarray of float32, shape (n, n_channels)
    sr : int
    """
    channels, sr = load_audio(path, sr, mono=False, max_duration=max_duration)
    resampled_by_soundfile = False
    if Path(os.fspath(path)).suffix.lower() in SOUNDFILE_EXTS:
        try:
            import soundfile as sf
            resampled_by_soundfile = int(sf.info(os.fspath(path)).samplerate) != sr
        except (RuntimeError, OSError, ValueError):
            resampled_by_soundfile = False      # FFmpeg decodes it: mixed down after resampling
    if resampled_by_soundfile:
        mono, _ = load_audio(path, sr, mono=True, max_duration=max_duration)
    else:
        mono = channels.mean(axis=1, dtype=np.float32)
    return mono, channels, sr
