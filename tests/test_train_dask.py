"""Training on a real Dask cluster (a LocalCluster of two worker processes): the same style bytes."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from gpchoreo.learn.compute import ComputeOptions
from gpchoreo.learn.corpus import CorpusEntry, load_manifest
from gpchoreo.learn.style import save_style
from gpchoreo.learn.training import train_style

from conftest import DATA

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=40)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def _bytes(style, path) -> bytes:
    save_style(style, path)
    return path.read_bytes()


def test_the_shared_corpus_trains_to_the_same_bytes_on_the_cluster(client, tmp_path):
    entries = load_manifest(DATA / "corpus.toml")
    here, report = train_style(entries, compute=ComputeOptions(jobs=1, cache=False))
    there, remote = train_style(entries, compute=ComputeOptions(client=client, cache=False))
    assert _bytes(there, tmp_path / "dask.npz") == _bytes(here, tmp_path / "here.npz")
    assert remote.used == report.used and remote.left_out == report.left_out
    assert remote.warnings == report.warnings


def _kill_a_busy_worker(client, done: dict):
    """SIGKILL a worker's process while it runs a task (its nanny starts a new one)."""
    pids = client.run(os.getpid)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        busy = [w for w, tasks in client.processing().items() if tasks and w in pids]
        if busy:
            time.sleep(0.3)                     # well inside the task
            os.kill(pids[busy[0]], signal.SIGKILL)
            done["killed"] = busy[0]
            return
        time.sleep(0.05)


def test_a_worker_that_dies_mid_run_has_its_tasks_rerun(client, tmp_path):
    entries = [CorpusEntry(motion=p, dance_id=p.stem) for p in sorted((DATA / "dances" / "mozuya").glob("*.vmd"))]
    here, _ = train_style(entries, compute=ComputeOptions(jobs=1, cache=False))
    done = {}
    killer = threading.Thread(target=_kill_a_busy_worker, args=(client, done))
    killer.start()
    there, report = train_style(entries, compute=ComputeOptions(client=client, cache=False))
    killer.join()
    assert "killed" in done
    assert len(report.used) == len(entries)
    assert _bytes(there, tmp_path / "dask.npz") == _bytes(here, tmp_path / "here.npz")
    client.wait_for_workers(2, timeout=60)


def test_a_bad_motion_is_reported_by_name_and_left_out(client, tmp_path):
    good = sorted((DATA / "dances" / "mozuya").glob("*.vmd"))[:2]
    bad = tmp_path / "cut_short.vmd"
    bad.write_bytes(good[0].read_bytes()[:900])
    entries = [CorpusEntry(motion=p, dance_id=p.stem) for p in [good[0], bad, good[1]]]
    _, report = train_style(entries, compute=ComputeOptions(client=client, cache=False))
    assert [p for p, _ in report.left_out] == [str(bad)]
    assert str(bad) in report.left_out[0][1]
    assert [p for p, *_ in report.used] == [str(good[0]), str(good[1])]
