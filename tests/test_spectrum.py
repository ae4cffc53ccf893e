import numpy as np

from gpchoreo.music.spectrum import power_chunks


def test_chunked_power_matches_librosa_stft():
    import librosa
    rng = np.random.default_rng(0)
    sr = 8000
    y = rng.normal(size=sr * 3 + 123).astype(np.float32)
    # tiny chunks so block edges are crossed many times
    blocks = list(power_chunks(y, sr, n_fft=512, hop=128, chunk_seconds=0.1))
    ours = np.concatenate([p for _, _, p in blocks], axis=0)
    assert [b[0] for b in blocks][1:] == [b[1] for b in blocks][:-1]
    ref = np.abs(librosa.stft(y, n_fft=512, hop_length=128, window="hann", center=True,
                              pad_mode="constant")) ** 2
    assert ours.shape == ref.T.shape
    assert np.allclose(ours, ref.T, rtol=1e-3, atol=1e-3)
