"""Training's per-motion work in a pool and from the cache: the same style bytes, whatever ran it."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from gpchoreo.learn.compute import ComputeOptions, PoolRunner
from gpchoreo.learn.corpus import CorpusEntry
from gpchoreo.learn.style import save_style
from gpchoreo.learn.training import train_style

from conftest import DATA

MOZUYA = sorted((DATA / "dances" / "mozuya").glob("*.vmd"))


def _entries(paths):
    return [CorpusEntry(motion=p, dance_id=p.stem) for p in paths]


def _bytes(style, tmp_path, name) -> bytes:
    path = tmp_path / name
    save_style(style, path)
    return path.read_bytes()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The style of the mozuya motions trained in this process, without a cache."""
    style, report = train_style(_entries(MOZUYA[:3]), compute=ComputeOptions(jobs=1, cache=False))
    return _bytes(style, tmp_path_factory.mktemp("ref"), "ref.npz"), report


def test_a_pool_gives_the_same_bytes_as_one_process(reference, tmp_path):
    style, _ = train_style(_entries(MOZUYA[:3]), compute=ComputeOptions(jobs=2, cache=False))
    assert _bytes(style, tmp_path, "pool.npz") == reference[0]


def _cached(folder) -> list[Path]:
    return sorted((Path(folder) / "motion-bars").rglob("*.npz"))


def test_the_cache_is_reused_and_adding_a_dance_computes_that_dance_only(reference, tmp_path, monkeypatch):
    import gpchoreo.learn.motion_bars as mb

    calls = []
    real = mb.motion_bars
    monkeypatch.setattr(mb, "motion_bars", lambda entry, *a: calls.append(entry.motion.name) or real(entry, *a))
    opts = ComputeOptions(jobs=1, cache_dir=tmp_path / "cache")
    cold, _ = train_style(_entries(MOZUYA[:2]), compute=opts)
    assert len(calls) == 2 and len(_cached(tmp_path / "cache")) == 2
    calls.clear()
    warm, _ = train_style(_entries(MOZUYA[:3]), compute=opts)
    assert calls == [MOZUYA[2].name]                      # the two cached motions were not recomputed
    assert _bytes(warm, tmp_path, "warm.npz") == reference[0]
    calls.clear()
    again, _ = train_style(_entries(MOZUYA[:3]), compute=opts)
    assert calls == [] and _bytes(again, tmp_path, "again.npz") == reference[0]


def test_damaged_or_stale_entries_are_recomputed_never_trusted(reference, tmp_path):
    opts = ComputeOptions(jobs=1, cache_dir=tmp_path / "cache")
    train_style(_entries(MOZUYA[:3]), compute=opts)
    files = _cached(tmp_path / "cache")
    assert len(files) == 3
    files[0].write_bytes(files[0].read_bytes()[: 1000])               # cut short by a crash
    with np.load(files[1], allow_pickle=False) as z:                 # a valid file with NaN curves
        arrays = {k: z[k] for k in z.files}
    arrays["curves"] = np.full_like(arrays["curves"], np.nan)
    np.savez(files[1], **arrays)
    files[2].write_bytes(b"not a zip at all")
    style, report = train_style(_entries(MOZUYA[:3]), compute=opts)
    assert _bytes(style, tmp_path, "redone.npz") == reference[0]
    assert len(report.used) == 3
    for f in files:                                                   # rewritten whole
        with np.load(f, allow_pickle=False) as z:
            assert np.isfinite(z["curves"]).all()


def test_an_entry_of_another_key_is_a_miss(tmp_path):
    from gpchoreo.io.cache import ArrayCache

    cache = ArrayCache(tmp_path)
    cache.put("k", "ab" * 32, {"x": np.arange(3.0)}, {})
    assert cache.get("k", "ab" * 32)[0]["x"].tolist() == [0.0, 1.0, 2.0]
    os.replace(cache.path("k", "ab" * 32), cache.path("k", "ab" * 31 + "cd"))
    assert cache.get("k", "ab" * 31 + "cd") is None


def test_the_cache_lives_in_the_user_cache_folder(tmp_path, monkeypatch):
    from gpchoreo.io.cache import default_folder

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_folder() == tmp_path / "xdg" / "gpchoreo"
    train_style(_entries(MOZUYA[:2]), compute=ComputeOptions(jobs=1))
    assert len(_cached(tmp_path / "xdg" / "gpchoreo")) == 2


def test_no_cache_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    train_style(_entries(MOZUYA[:2]), compute=ComputeOptions(jobs=1, cache=False))
    assert not (tmp_path / "xdg").exists()


def test_a_bad_motion_is_left_out_by_name_in_a_pool(tmp_path):
    bad = tmp_path / "broken.vmd"
    bad.write_bytes(MOZUYA[0].read_bytes()[:700])
    _, report = train_style(_entries([bad] + MOZUYA[:2]), compute=ComputeOptions(jobs=2, cache=False))
    assert [p for p, _ in report.left_out] == [str(bad)]
    assert str(bad) in report.left_out[0][1]
    assert len(report.used) == 2


def _die_once(marker: str) -> int:
    """Kill the worker process the first time (a worker lost to the OOM killer), then answer."""
    if not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(9)
    return os.getpid()


def test_a_task_whose_worker_died_runs_again(tmp_path):
    runner = PoolRunner(2)
    try:
        runner.submit(_die_once, str(tmp_path / "died"))
        _, pid = runner.next_done()
    finally:
        runner.close()
    assert (tmp_path / "died").exists() and pid != os.getpid()


def test_jobs_must_be_a_whole_number():
    from gpchoreo.errors import ParameterError

    for bad in (0, -1, 1.5, True):
        with pytest.raises(ParameterError):
            ComputeOptions(jobs=bad)


def test_the_pool_never_forks_a_process_that_runs_other_threads():
    """A thread holding a lock at fork time would leave a forked worker waiting on it forever (a Dask client's
    loop thread did, in one test run): with another thread alive the pool's workers come from a forkserver."""
    import threading

    from gpchoreo.learn.compute import _start_context

    others = [t for t in threading.enumerate() if t is not threading.main_thread() and t.is_alive()]
    if not others:
        assert _start_context(()).get_start_method() == "fork"
    stop = threading.Event()
    t = threading.Thread(target=stop.wait, daemon=True)
    t.start()
    try:
        assert _start_context(()).get_start_method() == "forkserver"
    finally:
        stop.set()
        t.join()


def test_the_style_does_not_depend_on_the_blas_thread_count(tmp_path):
    """OpenBLAS splits a product's sums between its threads: the shared corpus's X-means BIC history (metadata)
    differed between a process with two threads and one started with OPENBLAS_NUM_THREADS=1, as Dask's nanny
    sets it. Both runs share a cache, so the second one is the clustering alone."""
    import subprocess
    import sys

    out = {}
    for threads in (2, 1):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=str(threads), XDG_CACHE_HOME=str(tmp_path / "cache"))
        out[threads] = tmp_path / f"threads{threads}.npz"
        subprocess.run([sys.executable, "-m", "gpchoreo", "train", str(DATA / "corpus.toml"), "-o", str(out[threads]),
                        "-q"], env=env, check=True, capture_output=True)
    assert out[1].read_bytes() == out[2].read_bytes()


def test_a_worker_that_runs_other_gpchoreo_code_is_refused():
    from gpchoreo.errors import ParameterError
    from gpchoreo.learn.compute import _on_worker
    from gpchoreo.learn.motion_bars import code_fingerprint

    assert _on_worker(code_fingerprint(), divmod, 7, 2) == (3, 1)
    with pytest.raises(ParameterError, match="other gpchoreo code"):
        _on_worker("0" * 64, divmod, 7, 2)


def test_glibc_reuses_freed_memory_on_a_dask_worker_and_gets_its_settings_back():
    """Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536, which freezes glibc's mmap threshold at
    128 KiB (the tasks took 1.65x the CPU): a task there runs with glibc's usual reuse, and the worker's own
    settings come back after it. What counts is the environment the process started with, not os.environ."""
    import subprocess
    import sys

    code = ("import os; os.environ['MALLOC_TRIM_THRESHOLD_'] = '1'; from gpchoreo.learn import compute as c; "
            "d = c._dask_malloc(); print(None if d is None else d[1]); "
            "cm = c._roomy_malloc(); cm.__enter__(); inner = c._roomy_malloc(); inner.__enter__(); "
            "n = c._malloc_users; inner.__exit__(None, None, None); cm.__exit__(None, None, None); "
            "print(n, c._malloc_users)")
    seen = {}
    for name, extra in (("plain", {}), ("dask", {"MALLOC_TRIM_THRESHOLD_": "65536"}),
                        ("own mmap", {"MALLOC_TRIM_THRESHOLD_": "65536", "MALLOC_MMAP_THRESHOLD_": "1048576"})):
        env = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_")} | extra
        seen[name] = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                    check=True).stdout.split()
    assert seen["plain"] == ["None", "0", "0"]            # os.environ set later: glibc never saw it
    assert seen["own mmap"] == ["None", "0", "0"]
    assert seen["dask"] == ["65536", "2", "0"]            # nested tasks: tuned once, restored after the last


def _blas_threads() -> list:
    from threadpoolctl import threadpool_info
    import gc
    gc.collect()     # a context collected unexited would undo the limit
    return sorted({i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"})


def test_a_pool_worker_keeps_one_blas_thread():
    runner = PoolRunner(2, preload=("scipy.linalg",))
    try:
        handles = [runner.submit(_blas_threads) for _ in range(2)]
        assert sorted(runner.next_done()[1] for _ in handles) == [[1], [1]]
    finally:
        runner.close()


@pytest.mark.parametrize("n_bars", [600, 2500])     # the Gram matrix (bars < samples) and the covariance
def test_the_clustering_product_has_the_same_bytes_on_every_core_as_on_one(n_bars):
    """The PCA's one big product runs on every core (compute.all_blas_threads): OpenBLAS splits a product
    by output blocks, so its bytes must not move with the thread count; eigh's must, so it stays on one."""
    from threadpoolctl import threadpool_limits

    from gpchoreo.learn.compute import all_blas_threads, available_cores

    rng = np.random.default_rng(5)
    Xc = rng.standard_normal((n_bars, 1500)) * np.geomspace(3.0, 0.01, 1500)
    with threadpool_limits(1):
        one = Xc @ Xc.T if n_bars <= 1500 else Xc.T @ Xc
        with all_blas_threads():
            if available_cores() > 1:
                assert max(_blas_threads()) > 1      # else the comparison would prove nothing
            every = Xc @ Xc.T if n_bars <= 1500 else Xc.T @ Xc
    assert np.array_equal(one, every)


def test_the_quaternion_check_gives_numpys_norms_bit_for_bit():
    from gpchoreo.learn.training import _min_quat_norm

    rng = np.random.default_rng(2)
    curves = rng.standard_normal((40, 32, 23)) * rng.uniform(0.01, 3.0, 23)
    groups = np.array([[3, 4, 5, 6], [10, 8, 9, 7], [19, 20, 21, 22]])
    expected = np.linalg.norm(curves[..., groups], axis=-1).min(axis=(1, 2))
    assert np.array_equal(_min_quat_norm(curves, groups), expected)
