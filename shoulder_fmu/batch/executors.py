"""Where a batch's chunks run: worker processes on this machine (``LocalExecutor``) or a Dask distributed cluster
(``DaskExecutor``). Both take ``submit(fn, *args)`` and give futures; the runner (``runner._execute``) restarts a
broken local pool."""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os

import shoulder_fmu
from shoulder_fmu.batch.worker import worker_version
from shoulder_fmu.errors import BatchError

#: What the forkserver imports once, so that each worker forked from it starts with them (~0.7 s of imports).
#: '__main__' takes effect only on Pythons with CPython gh-126631 fixed; before, each worker runs the main script's
#: top level again, which is cheap once the package is preloaded.
FORKSERVER_PRELOAD = ["__main__", "shoulder_fmu.batch", "pyarrow.parquet"]


def start_forkserver(context) -> None:
    """Start this process's forkserver (once) with FORKSERVER_PRELOAD imported in it.

    The forkserver is a new ``python -c`` whose sys.path starts with the working directory (CPython before the
    gh-117378 fix, 3.11 among them, ignores the parent's sys.path there). Run from a source checkout,
    ``shoulder_fmu`` then resolved to the unbuilt sources, the preload failed silently and every worker imported
    the package on its first chunk: 0.8-2 s of each batch on a 2-core machine. PYTHONSAFEPATH=1 (while the
    forkserver starts) leaves the directory out."""
    from multiprocessing import forkserver

    context.set_forkserver_preload(FORKSERVER_PRELOAD)
    saved = os.environ.get("PYTHONSAFEPATH")
    os.environ["PYTHONSAFEPATH"] = "1"
    try:
        forkserver.ensure_running()
    finally:
        if saved is None:
            del os.environ["PYTHONSAFEPATH"]
        else:
            os.environ["PYTHONSAFEPATH"] = saved


class LocalExecutor:
    """Worker processes on this machine (forkserver: each worker starts from a clean process with the package
    imported once). A worker that dies breaks the pool; the runner then starts a new one."""

    name = "local"

    def __init__(self, workers: int):
        self.workers = workers
        self._pool = None

    def warm(self):
        """Start the forkserver now (it imports the package while the client reads the tasks)."""
        start_forkserver(multiprocessing.get_context("forkserver"))

    def start(self):
        context = multiprocessing.get_context("forkserver")
        start_forkserver(context)
        self._pool = concurrent.futures.ProcessPoolExecutor(self.workers, mp_context=context)

    def submit(self, fn, *args):
        return self._pool.submit(fn, *args)

    def broken(self, exc: BaseException) -> bool:
        return isinstance(exc, concurrent.futures.process.BrokenProcessPool)

    def restart(self):
        self.close()
        self.start()

    def close(self):
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor:
    """A Dask distributed cluster: a scheduler address (tcp://HOST:PORT) or a connected ``distributed.Client``.
    A worker that dies is replaced and its work rescheduled by Dask; ``retries`` reruns a chunk whose call raised."""

    name = "dask"

    def __init__(self, scheduler=None, client=None, retries: int = 2, timeout_s: float = 30.0):
        self.scheduler, self.client, self.retries, self.timeout_s = scheduler, client, retries, timeout_s
        self._own = client is None

    def warm(self):
        pass

    def start(self):
        try:
            import distributed
        except ImportError:  # pragma: no cover - a dependency of the package
            raise BatchError("--scheduler needs the 'distributed' package (pip install distributed)") from None
        if self.client is None:
            try:
                self.client = distributed.Client(self.scheduler, timeout=self.timeout_s)
            except (OSError, TimeoutError) as exc:
                raise BatchError(f"cannot connect to the Dask scheduler {self.scheduler}: {exc}") from None
        versions = self.client.run(worker_version)
        wrong = {w: v for w, v in versions.items() if v != shoulder_fmu.__version__}
        if not versions:
            raise BatchError(f"the Dask cluster at {self.client.scheduler.address} has no workers")
        if wrong:
            raise BatchError(f"workers run shoulder_fmu {sorted(set(wrong.values()))}, this client "
                             f"{shoulder_fmu.__version__}: install the same version everywhere")
        self.workers = len(versions)

    def submit(self, fn, *args):
        return self.client.submit(fn, *args, pure=False, retries=self.retries)

    def broken(self, exc: BaseException) -> bool:
        return False

    def restart(self):  # pragma: no cover - never broken
        pass

    def close(self):
        if self._own and self.client is not None:
            self.client.close()
            self.client = None
