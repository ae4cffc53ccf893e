"""Where training's per-motion tasks run: in this process, a pool of processes, or a Dask cluster.

Every task is a plain function of plain data (:mod:`gpchoreo.learn.motion_bars`), so the three give
the same results; they are gathered in corpus order, so the style's bytes do not depend on which
task finished first or on how many workers there were.

Every task, and the clustering after them, runs on one BLAS thread (:func:`one_blas_thread`), wherever it
runs: OpenBLAS splits a product's sums between its threads, so the same seed gave another X-means BIC
history in a process started with ``OPENBLAS_NUM_THREADS=1`` (as Dask's nanny sets it, for its workers
and for the process that started them) than in one with a thread per core. One thread is also faster
here: the products are small and the workers already use every core.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import threading
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

from ..errors import ParameterError

#: A task whose worker process died is run again this many times before training gives up.
RETRIES = 2


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the system tells it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class ComputeOptions:
    """How training runs its per-motion work.

    Parameters
    ----------
    jobs : int, optional
        Worker processes for the per-motion analysis and GP fits (default: all cores; 1 = in this
        process). Ignored with ``client``.
    cache : bool
        Reuse per-motion results from the user's cache folder, and keep new ones there.
    cache_dir : str or PathLike, optional
        Another cache folder (default: :func:`gpchoreo.io.cache.default_folder`).
    client : dask.distributed.Client, optional
        Send the tasks to this Dask cluster instead (the workers need gpchoreo installed; they are
        sent the motions' bytes, so they need not see the files).
    """

    jobs: int | None = None
    cache: bool = True
    cache_dir: object = None
    client: object = None

    def __post_init__(self):
        if self.jobs is not None and (isinstance(self.jobs, bool) or not isinstance(self.jobs, int)
                                      or self.jobs < 1):
            raise ParameterError(f"jobs must be a whole number >= 1, got {self.jobs!r}")
        if self.client is not None and not callable(getattr(self.client, "submit", None)):
            raise ParameterError(f"client must be a dask.distributed.Client, got {type(self.client).__name__}")

    @property
    def n_jobs(self) -> int:
        """Worker processes a pool would get."""
        return self.jobs if self.jobs is not None else available_cores()


class InlineRunner:
    """Runs each task in this process when its result is asked for."""

    def __init__(self):
        self._todo = []

    def submit(self, fn, *args):
        handle = object()
        self._todo.append((handle, fn, args))
        return handle

    def next_done(self):
        """``(handle, result)`` of the next task (its exception propagates)."""
        handle, fn, args = self._todo.pop(0)
        with training_numerics():
            return handle, fn(*args)

    def close(self, wait: bool = True):
        self._todo.clear()


#: glibc's mallopt parameters, its static mmap threshold (what it keeps once a threshold is set), and ours.
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_GLIBC_MMAP_THRESHOLD = 128 * 1024
_ROOMY = {"mmap": 32 * 1024 * 1024, "trim": 64 * 1024 * 1024}
_malloc_lock = threading.Lock()
_malloc_users = 0


def _dask_malloc():
    """glibc (ctypes) and its trim threshold when this process started with a trim threshold and no mmap one.

    Dask's nanny starts its workers with ``MALLOC_TRIM_THRESHOLD_=65536``; setting it also freezes glibc's
    mmap threshold at 128 KiB, so every temporary array above that is mapped and unmapped afresh, page
    faults and all. The per-motion tasks, made of such temporaries, took 1.65x the CPU time there that
    they take in a plain process (``benchmarks/train.py``). What glibc read is the environment the process
    started with (``/proc/self/environ``), not ``os.environ``: starting a LocalCluster sets the variable
    in ``os.environ`` of the process that starts it, whose own malloc never saw it.
    """
    try:
        with open("/proc/self/environ", "rb") as f:
            start = dict(v.split(b"=", 1) for v in f.read().split(b"\0") if b"=" in v)
        if b"MALLOC_MMAP_THRESHOLD_" in start:
            return None
        trim = int(start[b"MALLOC_TRIM_THRESHOLD_"])
        import ctypes
        libc = ctypes.CDLL("libc.so.6")
        return (libc, trim) if hasattr(libc, "mallopt") and hasattr(libc, "malloc_trim") else None
    except (KeyError, ValueError, OSError):   # no such setting, not Linux, or not glibc
        return None


@contextlib.contextmanager
def _roomy_malloc():
    """Within: glibc keeps freed memory for reuse, as it does by default; after the last task: Dask's settings.

    The worker's own thresholds come back (the environment's trim threshold, glibc's static 128 KiB mmap
    threshold) and the memory kept is handed back to the system (``malloc_trim``), as Dask wants.
    """
    global _malloc_users
    dask = _dask_malloc()
    if dask is None:
        yield
        return
    libc, trim = dask
    with _malloc_lock:
        if _malloc_users == 0:
            libc.mallopt(_M_MMAP_THRESHOLD, _ROOMY["mmap"])
            libc.mallopt(_M_TRIM_THRESHOLD, _ROOMY["trim"])
        _malloc_users += 1
    try:
        yield
    finally:
        with _malloc_lock:
            _malloc_users -= 1
            if _malloc_users == 0:
                libc.mallopt(_M_MMAP_THRESHOLD, _GLIBC_MMAP_THRESHOLD)
                libc.mallopt(_M_TRIM_THRESHOLD, trim)
                libc.malloc_trim(0)


def one_blas_thread():
    """A context in which numpy's and scipy's BLAS and LAPACK run on one thread (see the module's docstring).

    The sums of a matrix product are split between BLAS threads, so their rounding, and from there a
    style's bytes, would depend on the thread count of the machine and of the environment.
    """
    import scipy.linalg  # noqa: F401 -- loads scipy's own OpenBLAS: a limit covers only the libraries loaded
    from threadpoolctl import threadpool_limits
    return threadpool_limits(1)


def all_blas_threads():
    """A context in which a matrix product may use every core: for the clustering's one big product.

    OpenBLAS splits a product between threads by blocks of its *output*; every element is still summed in
    one thread, in one order, so ``X @ X.T`` has the same bytes on one thread or on all of them
    (``tests/test_train_compute.py`` checks it on the Gram matrix). Its eigen-solvers and matrix-vector
    products split their sums, so everything else stays on one thread (:func:`one_blas_thread`). Only the
    process that clusters uses it, after the tasks: the pool's workers are idle then.
    """
    from threadpoolctl import threadpool_limits
    return threadpool_limits(available_cores(), user_api="blas")


@contextlib.contextmanager
def training_numerics():
    """One BLAS thread (:func:`one_blas_thread`) and glibc's usual reuse of freed memory (:func:`_roomy_malloc`)."""
    with one_blas_thread(), _roomy_malloc():
        yield


def _limit_threads():
    """A pool worker's :func:`training_numerics` for good (the process is ours); Ctrl-C is the parent's."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent stops the pool; a worker must not die of it
    global _worker_numerics
    _worker_numerics = training_numerics()   # kept: a context collected unexited would close, undoing it
    _worker_numerics.__enter__()


_worker_numerics = None


def _start_context(preload):
    """fork where there is one and this process runs no other thread; else forkserver, else the default.

    A thread that holds a lock while the process forks leaves the child waiting on it forever (seen: a Dask
    client's event-loop thread left running, and the forked worker hung in its first file read). Forkserver's
    workers fork from a clean single-threaded server instead; they import the caller's main module as
    ``__mp_main__``, so a script that trains in a pool then needs ``if __name__ == "__main__":``, as with any
    multiprocessing code.
    """
    import multiprocessing as mp
    import threading

    methods = mp.get_all_start_methods()
    others = [t for t in threading.enumerate() if t is not threading.main_thread() and t.is_alive()]
    if "fork" in methods and not others:
        return mp.get_context("fork")
    if "forkserver" in methods:
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(list(preload))
        return ctx
    return None


class PoolRunner:
    """A process pool; a task whose worker died (killed, out of memory) runs again in a new pool."""

    def __init__(self, jobs: int, preload=()):
        import importlib
        import multiprocessing as mp
        self.jobs = jobs
        # fork where it is safe (:func:`_start_context`): the workers start with the tasks' modules imported
        # here (``preload``) and a user's script is not run again in each of them, as spawn and forkserver would
        for name in preload:
            importlib.import_module(name)
        self._ctx = _start_context(preload)
        self._pool = self._new_pool()
        self._tasks = {}     # future -> (handle, fn, args, tries)

    def _new_pool(self):
        return ProcessPoolExecutor(max_workers=self.jobs, mp_context=self._ctx, initializer=_limit_threads)

    def submit(self, fn, *args):
        handle = object()
        self._tasks[self._pool.submit(fn, *args)] = (handle, fn, args, 0)
        return handle

    def next_done(self):
        while True:
            done, _ = wait(list(self._tasks), return_when=FIRST_COMPLETED)
            fut = next(iter(done))
            handle, fn, args, tries = self._tasks.pop(fut)
            try:
                return handle, fut.result()
            except BrokenProcessPool:
                if tries >= RETRIES:
                    raise
                self._restart([(handle, fn, args, tries)])

    def _restart(self, failed):
        """A worker died: every unfinished task (and the failed one) goes to a fresh pool."""
        again = failed + [t for f, t in self._tasks.items() if not (f.done() and f.exception() is None)]
        finished = {f: t for f, t in self._tasks.items() if f.done() and f.exception() is None}
        # the broken pool's threads are joined before the next fork: a thread that holds a lock
        # while the process forks leaves the child waiting on it forever
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = self._new_pool()
        self._tasks = dict(finished)
        for handle, fn, args, tries in again:
            self._tasks[self._pool.submit(fn, *args)] = (handle, fn, args, tries + 1)

    def close(self, wait: bool = True):
        self._pool.shutdown(wait=wait, cancel_futures=True)


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """Digest of gpchoreo's own source and the numeric libraries' versions: new code, new cache keys, and a
    Dask worker whose digest differs is refused (:func:`_on_worker`)."""
    from pathlib import Path

    import numpy as np
    import scipy

    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256(f"numpy {np.__version__} scipy {scipy.__version__}".encode())
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def _on_worker(code: str, fn, *args):
    """``fn(*args)`` on a Dask worker, on one BLAS thread; refused where the worker runs other gpchoreo code.

    A worker with another copy of gpchoreo (an older install, another checkout on its path) computes
    other bar models, and the style would silently differ from the one this process would train. The
    task runs with glibc's usual reuse of freed memory (:func:`_roomy_malloc`).
    """
    if code_fingerprint() != code:
        package = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        raise ParameterError(f"a Dask worker runs other gpchoreo code ({package}) than this process: install the "
                             f"same gpchoreo on every worker")
    with training_numerics():
        return fn(*args)


class DaskRunner:
    """Tasks on a Dask cluster; the scheduler reruns those of a worker that died."""

    def __init__(self, client):
        from distributed import as_completed

        self.client = client
        self._code = code_fingerprint()
        self._done = as_completed(loop=client.loop)
        self._handles = {}      # future key -> (handle, future)

    def submit(self, fn, *args):
        fut = self.client.submit(_on_worker, self._code, fn, *args, pure=False, retries=RETRIES)
        handle = object()
        self._handles[fut.key] = (handle, fut)
        self._done.add(fut)
        return handle

    def next_done(self):
        fut = next(self._done)
        handle, _ = self._handles.pop(fut.key)
        result = fut.result()
        fut.release()
        return handle, result

    def close(self, wait: bool = True):
        for _, fut in self._handles.values():
            fut.cancel()
        self._handles.clear()
        self._done.clear()


def connect_dask(address: str, timeout: float = 10.0):
    """A Dask client for the scheduler at ``address`` (``tcp://host:8786``).

    Raises
    ------
    ParameterError
        When dask.distributed is not installed (``pip install gpchoreo[dask]``) or no scheduler answers.
    """
    try:
        from distributed import Client
    except ImportError:
        raise ParameterError("--dask needs dask.distributed: pip install 'gpchoreo[dask]'") from None
    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ParameterError(f"no Dask scheduler answers at {address}: {exc}") from None


def runner_for(options: ComputeOptions, n_tasks: int, preload=()):
    """The runner ``options`` ask for (a pool only when there are tasks for more than one worker).

    ``preload`` names the modules a pool's workers start with (imported here before they fork).
    """
    if options.client is not None:
        return DaskRunner(options.client)
    jobs = min(options.n_jobs, n_tasks)
    return PoolRunner(jobs, preload) if jobs > 1 else InlineRunner()
