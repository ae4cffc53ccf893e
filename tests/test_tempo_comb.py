"""The tempo comb does not halve the tempo of a two-bar loop (music/tempo.py, issue 9 round 5)."""

import numpy as np
import pytest

from gpchoreo.music import features, tempo
from gpchoreo.music.tempo import estimate_tempo

SR = 22050


def _loop_envelope(seed, bpm=130.0, seconds=30.0, n_random=16):
    """Onset envelope of a two-bar loop repeated exactly: eight beats at ``bpm`` plus ``n_random`` onsets at
    random times inside the loop."""
    rng = np.random.default_rng(seed)
    fps = SR / features.HOP
    n = int(seconds * fps)
    period = 60.0 / bpm * fps
    length = 8 * period
    times = np.concatenate([np.arange(8) * period, rng.uniform(0, length, n_random)])
    amps = np.concatenate([np.ones(8), rng.uniform(0.5, 2.0, n_random)])
    env = np.zeros(n)
    for r in range(int(n / length) + 1):
        for t, a in zip(times + r * length, amps):
            i = int(round(t))
            if i < n - 1:
                env[i] += a
                env[i + 1] += 0.5 * a
    return env + 0.05 * rng.random(n), fps


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_two_bar_loop_keeps_its_tempo(seed, monkeypatch):
    env, fps = _loop_envelope(seed)
    assert estimate_tempo(env, fps)[0] == pytest.approx(130.0, rel=0.02)
    # the comb over 1..4 periods only (before) reached the loop's length at half the tempo, not at the tempo
    comb = tempo._comb
    monkeypatch.setattr(tempo, "_comb", lambda r, lags, span=None: comb(r, lags))
    assert estimate_tempo(env, fps)[0] == pytest.approx(65.0, rel=0.02)
