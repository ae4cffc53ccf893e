"""The style file: training on real dances, safe save/load, refusal of foreign or damaged files."""

import json
import zipfile

import numpy as np
import pytest

from gpchoreo.learn.corpus import CorpusEntry, collect_entries, load_manifest
from gpchoreo.errors import InvalidFileError, ParameterError
from gpchoreo.learn.style import default_style_path, load_default_style, load_style, save_style
from gpchoreo.learn.training import train_style


def _small_corpus(data_dir):
    return [CorpusEntry(data_dir / "dances/galaxias/galaxias_miku_v2.vmd", dance_id="galaxias"),
            CorpusEntry(data_dir / "dances/magic_of_xyz/magic_of_xyz.vmd", dance_id="magic_of_xyz"),
            CorpusEntry(data_dir / "non_dance/Realistic Standing.vmd", dance_id="standing")]


@pytest.fixture(scope="session")
def small_style(data_dir):
    return train_style(_small_corpus(data_dir), seed=0)


def test_training_on_real_dances_reports_what_it_used(small_style):
    style, report = small_style
    assert [u[0].split("/")[-1] for u in report.used] == ["galaxias_miku_v2.vmd", "magic_of_xyz.vmd"]
    assert len(report.left_out) == 1 and "Realistic Standing" in report.left_out[0][0]
    assert style.n_clusters >= 2
    assert len(style.member_cluster) == report.n_bars > 50
    # every bar belongs to a cluster and transitions only count consecutive bars of one dance
    assert style.transitions.sum() <= report.n_bars - len(report.used)
    assert np.all(np.bincount(style.member_cluster, minlength=style.n_clusters) > 0)
    # a medoid is a real member of its own cluster
    assert np.all(style.member_cluster[style.medoid_member] == np.arange(style.n_clusters))
    # stored quaternions are unit length after averaging
    enc = style.encoder()
    qcols = [i for i, c in enumerate(enc.columns_) if c[1] == "quat"]
    q = style.centroids[..., qcols].reshape(style.n_clusters, style.centroids.shape[1], -1, 4)
    assert np.allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-6)


def test_training_is_deterministic(small_style, data_dir):
    a, _ = small_style                       # trained once for the module already: train again, compare
    b, _ = train_style(_small_corpus(data_dir), seed=0)
    assert np.array_equal(a.member_cluster, b.member_cluster)
    assert np.allclose(a.medoids, b.medoids)


def test_save_load_round_trip(small_style, tmp_path):
    style, _ = small_style
    path = tmp_path / "s.npz"
    save_style(style, path)
    back = load_style(path)
    assert back.n_clusters == style.n_clusters
    # curves are stored at float16 (0.05°, 0.6 mm); the medoids are rebuilt from the member curves
    assert np.allclose(back.medoids, style.medoids, rtol=2e-3, atol=2e-3)
    assert np.array_equal(back.medoids, back.member_curves[back.medoid_member])
    assert back.metadata["encoder"] == style.metadata["encoder"]
    assert np.array_equal(back.member_cluster, style.member_cluster)
    # no pickled objects inside: every array loads with allow_pickle=False
    with np.load(path, allow_pickle=False) as z:
        assert all(z[n].dtype != object for n in z.files)


def test_a_style_file_has_the_same_bytes_every_time_and_stores_its_member_curves(small_style, tmp_path, monkeypatch):
    import time

    style, _ = small_style
    save_style(style, tmp_path / "a.npz")
    later = time.time() + 86400 * 400            # a zip member written with the clock's date would differ
    monkeypatch.setattr(time, "time", lambda: later)
    save_style(style, tmp_path / "b.npz")
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    with zipfile.ZipFile(tmp_path / "a.npz") as zf:
        kinds = {i.filename: i.compress_type for i in zf.infolist()}
    assert kinds.pop("member_curves.npy") == zipfile.ZIP_STORED
    assert set(kinds.values()) == {zipfile.ZIP_DEFLATED}
    # the arrays are the ones np.savez_compressed would have written
    with np.load(tmp_path / "a.npz", allow_pickle=False) as z:
        assert np.array_equal(z["member_curves"], style.member_curves.astype(np.float16))
        assert np.array_equal(z["member_cluster"], style.member_cluster.astype(np.int32))


def test_damaged_and_foreign_style_files_are_refused(small_style, tmp_path):
    style, _ = small_style
    good = tmp_path / "good.npz"
    save_style(style, good)
    data = good.read_bytes()
    for cut in (0, 10, len(data) // 2, len(data) - 5):
        bad = tmp_path / f"cut{cut}.npz"
        bad.write_bytes(data[:cut])
        with pytest.raises(InvalidFileError):
            load_style(bad)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, a=np.arange(3))
    with pytest.raises(InvalidFileError, match="not a gpchoreo style"):
        load_style(foreign)
    # another schema version
    newer = tmp_path / "newer.npz"
    with zipfile.ZipFile(good) as zin, zipfile.ZipFile(newer, "w") as zout:
        for item in zin.namelist():
            raw = zin.read(item)
            if item == "metadata.npy":
                from io import BytesIO
                meta = json.loads(np.load(BytesIO(raw)).tobytes().decode())
                meta["schema_version"] = 99
                buf = BytesIO()
                np.save(buf, np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8))
                raw = buf.getvalue()
            zout.writestr(item, raw)
    with pytest.raises(InvalidFileError, match="version 99"):
        load_style(newer)
    with pytest.raises(InvalidFileError):
        load_style(tmp_path)
    with pytest.raises(InvalidFileError, match="not found"):
        load_style(tmp_path / "missing.npz")


def test_no_usable_dance_is_a_clear_error(data_dir):
    entries = [CorpusEntry(data_dir / "non_dance/Realistic Standing.vmd"),
               CorpusEntry(data_dir / "non_dance/good_mood_loop_140f_no_movement.vmd")]
    with pytest.raises(ParameterError, match="no dance with a usable beat grid"):
        train_style(entries)


def test_manifest_reading_and_errors(data_dir, tmp_path):
    entries = load_manifest(data_dir / "corpus.toml")
    wave = [e for e in entries if e.dance_id == "wavefile"]
    assert len(wave) == 2 and wave[0].audio.name == "wavefile_short.mp3" and wave[0].audio_start_frame == 155
    loops = [e for e in entries if e.dance_id == "dance_loops"]
    assert loops and all(e.bpm == 120 for e in loops)
    bad = tmp_path / "bad.toml"
    bad.write_text('[[dance]]\nmotions = ["nope.vmd"]\n')
    with pytest.raises(InvalidFileError, match="not found"):
        load_manifest(bad)
    bad.write_text('[[dance]]\nmotions = ["x.vmd"]\ntempo = 3\n')
    with pytest.raises(InvalidFileError, match="unknown field"):
        load_manifest(bad)
    bad.write_text("this is = = not toml")
    with pytest.raises(InvalidFileError, match="TOML"):
        load_manifest(bad)
    with pytest.raises(ParameterError, match="no .vmd"):
        collect_entries([tmp_path])


def test_default_style_ships_and_loads():
    assert default_style_path().stat().st_size < 3 * 1024 * 1024   # every member's curve ships (render="members")
    style = load_default_style()
    # trained only on motions whose terms allow derived data
    ids = {s["dance_id"] for s in style.metadata["sources"]}
    assert ids <= {"wavefile", "galaxias", "magic_of_xyz", "suki_yuki_maji_magic", "spring_shower"}
    assert (style.cluster_support() >= 3).sum() >= 5


@pytest.mark.parametrize("shape", [(40, 300), (300, 40)])
def test_pca_scores_match_scikit_learn(shape):
    from sklearn.decomposition import PCA

    from gpchoreo.learn.training import _pca
    rng = np.random.default_rng(0)
    X = rng.normal(size=shape) * np.linspace(5, 0.1, shape[1])
    ours = _pca(X, var_kept=0.9)
    ref = PCA(n_components=ours.shape[1], svd_solver="full").fit(X)
    assert np.isclose(ref.explained_variance_ratio_[:-1].sum(), 0.9, atol=0.05) or \
        ref.explained_variance_ratio_.sum() >= 0.9
    assert np.allclose(np.abs(ours), np.abs(ref.transform(X)), atol=1e-8)


def test_mirrored_members_are_the_mirror_images_and_survive_the_file(data_dir, tmp_path):
    from gpchoreo.body.mirror import mirror_poses

    entries = [CorpusEntry(data_dir / "dances/galaxias/galaxias_miku_v2.vmd", dance_id="galaxias")]
    style, report = train_style(entries, seed=0, mirror=True)
    enc = style.encoder()
    tw = style.member_twin
    mirrored = np.nonzero(tw >= 0)[0]
    assert len(mirrored) == report.n_mirrored == len(tw) // 2
    assert np.all(tw[tw[mirrored]] == -1)                              # a mirror image mirrors a real bar
    np.testing.assert_allclose(style.member_curves[mirrored], mirror_poses(enc, style.member_curves[tw[mirrored]]))
    np.testing.assert_allclose(style.member_drift[mirrored], mirror_poses(enc, style.member_drift[tw[mirrored]]))
    assert np.array_equal(style.member_bar[mirrored], style.member_bar[tw[mirrored]])
    path = tmp_path / "m.npz"
    save_style(style, path)
    with np.load(path, allow_pickle=False) as z:
        assert z["member_curves"].shape[0] == len(tw) - len(mirrored)   # mirror images are not stored
        assert z["member_curves"].dtype == np.float16
    back = load_style(path)
    scale = np.abs(style.member_curves).max()
    assert np.abs(back.member_curves - style.member_curves).max() < 1e-3 * max(1.0, scale)
    np.testing.assert_array_equal(back.member_twin, tw)


def test_training_without_mirror_has_no_twins(data_dir):
    entries = [CorpusEntry(data_dir / "dances/galaxias/galaxias_miku_v2.vmd", dance_id="galaxias")]
    style, report = train_style(entries, seed=0)
    assert np.all(style.member_twin == -1) and report.n_mirrored == 0
    assert style.metadata["mirror"] is False


def test_a_travelling_dancer_leaves_no_seam_at_the_downbeat(data_dir):
    """glass_bead travels across the floor within its bars: its horizontal positions are detrended
    before the GP, so the periodic curve spreads the way back over the bar instead of jumping back
    across the downbeat (with the trend left in, the 4 steps around the downbeat held a third of the
    horizontal path; evenly spread they hold 4/32)."""
    entries = [e for e in load_manifest(data_dir / "corpus.toml") if e.dance_id == "glass_bead"][:1]
    style, _ = train_style(entries, seed=0)
    enc = style.encoder()
    cols = [i for i, (_, kind, comp) in enumerate(enc.columns_) if kind == "pos" and comp in ("x", "z")]
    c = style.member_curves[:, :, cols].astype(np.float64)
    step = np.linalg.norm(np.roll(c, -1, axis=1) - c, axis=2)          # (N, P): phase k -> k + 1
    near = step[:, [-2, -1, 0, 1]].sum(axis=1) / step.sum(axis=1)
    assert near.mean() < 0.2
    # the stored drift still keeps the dancer on the spot: no horizontal travel is added back
    assert np.all(style.member_drift[:, cols] == 0)
