"""Baselines: random real bars pasted onto a song, the paper as written, gpchoreo's defaults."""

from __future__ import annotations

import numpy as np
import pytest

from gpchoreo.measure import baselines as B
from gpchoreo.music.beatgrid import BeatGrid
from gpchoreo.learn.corpus import load_manifest
from gpchoreo.errors import ParameterError
from gpchoreo.body.pose import PoseEncoder
from gpchoreo.make.timeline import plan_frames

DANCES = ("galaxias", "magic_of_xyz")


@pytest.fixture(scope="session")
def entries(data_dir):
    return [e for e in load_manifest(data_dir / "corpus.toml") if e.dance_id in DANCES]


@pytest.fixture(scope="session")
def bars(entries):
    return B.corpus_bars_of(entries, PoseEncoder())


@pytest.fixture(scope="session")
def tiny_style(entries):
    from gpchoreo.learn.training import train_style
    style, _ = train_style(entries)
    return style


@pytest.fixture(scope="session")
def song():
    # a song with a tempo change: bars have their own lengths
    t = np.concatenate([0.4 + 0.5 * np.arange(16), 8.4 + 0.45 * np.arange(1, 17)])
    return BeatGrid(t, np.arange(len(t)) % 4 + 1), 16.0


def test_resample_at_own_phases_is_identity(bars):
    b = bars[3]
    np.testing.assert_allclose(B.resample_bar(b, b.phases), b.poses, atol=1e-12)


def test_random_bars_pastes_resampled_real_bars(bars, song):
    grid, duration = song
    enc = PoseEncoder()
    motion, picks = B.random_bars(bars, grid, duration, seed=3, encoder=enc, audio_start_frame=12)
    assert motion.n_frames == 12 + int(np.ceil(duration * 30)) + 1
    assert picks.shape == (grid.n_bars,) and picks.min() >= 0 and picks.max() < len(bars)
    assert len(set(picks.tolist())) > 1
    plan = plan_frames(grid, (np.arange(motion.n_frames) - 12) / 30.0)
    cols = enc.columns_
    for k in (0, 5, grid.n_bars - 1):
        sel = np.nonzero(plan.bar == k)[0]
        expect = B.resample_bar(bars[picks[k]], plan.phase[sel])
        for c, (bone, kind, comp) in enumerate(cols):
            j = motion.bone_index(bone)
            if kind == "pos":
                np.testing.assert_allclose(motion.positions[sel, j, "xyz".index(comp)], expect[:, c], atol=1e-9)
        # rotations: the resampled quaternion, renormalised (up to sign)
        for bone in enc.bones:
            qc = [cols.index((bone, "quat", x)) for x in "xyzw"]
            q = expect[:, qc] / np.linalg.norm(expect[:, qc], axis=1, keepdims=True)
            got = motion.quaternions[sel, motion.bone_index(bone)]
            np.testing.assert_allclose(np.abs(np.sum(q * got, axis=1)), 1.0, atol=1e-9)
    # same seed, same dance
    same = B.random_bars(bars, grid, duration, seed=3, encoder=enc, audio_start_frame=12)[0]
    np.testing.assert_array_equal(same.quaternions, motion.quaternions)


def test_random_bars_from_entries_matches_bars(entries, bars, song):
    grid, duration = song
    m1, p1 = B.random_bars(entries, grid, duration, seed=1)
    m2, p2 = B.random_bars(bars, grid, duration, seed=1)
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_allclose(m1.positions, m2.positions)


def test_paper_and_default_make_full_length_dances(tiny_style, song):
    grid, duration = song
    K = tiny_style.n_clusters
    m, c = B.paper(tiny_style, grid, duration, seed=5, audio_start_frame=30)
    assert m.n_frames == 30 + int(np.ceil(duration * 30)) + 1
    assert c.shape == (grid.n_bars,) and 0 <= c.min() and c.max() < K
    # the first cluster is uniform over all clusters, drawn first from the seed
    assert c[0] == int(np.random.default_rng(5).integers(0, K))
    m2, c2 = B.paper(tiny_style, grid, duration, seed=5, audio_start_frame=30)
    np.testing.assert_array_equal(m.quaternions, m2.quaternions)
    d, dc = B.gpchoreo_default(tiny_style, grid, duration, seed=5, audio_start_frame=30)
    assert d.n_frames == m.n_frames and dc.shape == c.shape
    # both dance (and evaluate) over the whole song
    from gpchoreo.measure.evaluate import evaluate_motion
    e_paper = evaluate_motion(m, grid, 30, duration=duration)["energy"]
    e_default = evaluate_motion(d, grid, 30, duration=duration)["energy"]
    assert e_paper > 0 and e_default > 0


def test_generate_dispatch_and_errors(tiny_style, bars, song):
    grid, duration = song
    m, labels = B.generate("random-bars", grid, duration, corpus=bars)
    assert labels is None and m.n_frames > 0
    with pytest.raises(ParameterError, match="corpus"):
        B.generate("random-bars", grid, duration)
    with pytest.raises(ParameterError, match="style"):
        B.generate("paper", grid, duration)
    with pytest.raises(ParameterError, match="unknown system"):
        B.generate("real", grid, duration, style=tiny_style)
    short = BeatGrid([0.3, 0.8], [3, 4])  # no downbeat: no bar
    with pytest.raises(ParameterError, match="shorter than one bar"):
        B.random_bars(bars, short, 1.0)
