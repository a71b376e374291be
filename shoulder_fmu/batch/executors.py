"""Where a batch's chunks run: worker processes on this machine (``LocalExecutor``) or a Dask distributed cluster
(``DaskExecutor``). Both take ``submit(fn, *args)`` and give futures; the runner (``runner._execute``) restarts a
broken local pool. ``shared_files`` says whether the workers can read a long task file themselves."""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import pathlib
import pickle
import secrets
import shutil
import tempfile

import shoulder_fmu
from shoulder_fmu.batch.worker import SharedFiles, file_content_digest, file_fingerprint, worker_version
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


def handed_over_in_a_file(folder: str, fn, *args) -> str:
    """Worker side of ``LocalExecutor.submit``: ``fn(*args)`` pickled into a file of ``folder``; its name is what
    the pool sends back. A pool's result is one message on a pipe shared by the workers: a worker killed while it
    writes a large one (a result table: hundreds of kB, many writes) leaves half a message, which CPython's
    ProcessPoolExecutor then waits for forever, so the batch hangs instead of restarting the pool. A message this
    short is written at once (below the pipe's atomic size, PIPE_BUF), whole or not at all."""
    result = fn(*args)
    descriptor, path = tempfile.mkstemp(dir=folder, suffix=".pickle")
    with os.fdopen(descriptor, "wb") as file:
        pickle.dump(result, file, protocol=pickle.HIGHEST_PROTOCOL)
    return path


def _taken_from_file(inner: concurrent.futures.Future, outer: concurrent.futures.Future) -> None:
    """Client side: ``outer`` gets the result ``inner``'s worker left in its file (removed), or its exception."""
    try:
        path = inner.result()
    except BaseException as exc:
        outer.set_exception(exc)
        return
    try:
        with open(path, "rb") as file:
            outer.set_result(pickle.load(file))
    except BaseException as exc:
        outer.set_exception(exc)
    finally:
        os.unlink(path)


class LocalExecutor:
    """Worker processes on this machine (forkserver: each worker starts from a clean process with the package
    imported once). A worker that dies breaks the pool; the runner then starts a new one. Results come back in
    files of a scratch folder (``handed_over_in_a_file``), so that a dying worker cannot hang the pool."""

    name = "local"

    def __init__(self, workers: int):
        self.workers = workers
        self._pool = None
        self._folder = None

    def warm(self):
        """Start the forkserver now (it imports the package while the client reads the tasks)."""
        start_forkserver(multiprocessing.get_context("forkserver"))

    def start(self):
        context = multiprocessing.get_context("forkserver")
        start_forkserver(context)
        self._pool = concurrent.futures.ProcessPoolExecutor(self.workers, mp_context=context)
        self._folder = tempfile.mkdtemp(prefix="shoulder_fmu_batch_")

    def shared_files(self, paths: list[pathlib.Path], output: pathlib.Path | None) -> tuple[SharedFiles | None, str]:
        """The workers run on this machine: they see its files."""
        return None, ""

    def submit(self, fn, *args):
        outer = concurrent.futures.Future()
        inner = self._pool.submit(handed_over_in_a_file, self._folder, fn, *args)
        inner.add_done_callback(lambda done: _taken_from_file(done, outer))
        return outer

    def broken(self, exc: BaseException) -> bool:
        return isinstance(exc, concurrent.futures.process.BrokenProcessPool)

    def restart(self):
        self.close()
        self.start()

    def close(self):
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._folder is not None:  # the files of workers killed after writing them
            shutil.rmtree(self._folder, ignore_errors=True)
            self._folder = None


class DaskExecutor:
    """A Dask distributed cluster: a scheduler address (tcp://HOST:PORT) or a connected ``distributed.Client``.
    A worker that dies is replaced and its work rescheduled by Dask; ``retries`` reruns a chunk whose call raised."""

    name = "dask"
    #: The file the client puts in the output folder for the workers to find (hidden: dataset readers skip it).
    MARKER = ".shoulder_fmu_client.{token}.tmp"

    def __init__(self, scheduler=None, client=None, retries: int = 2, timeout_s: float = 30.0):
        self.scheduler, self.client, self.retries, self.timeout_s = scheduler, client, retries, timeout_s
        self._own = client is None
        self.workers = 0
        self._marker: pathlib.Path | None = None  # the client's file in the output folder, and what it holds
        self._token = ""

    def warm(self):
        pass

    def shared_files(self, paths: list[pathlib.Path], output: pathlib.Path | None) -> tuple[SharedFiles | None, str]:
        """Whether every worker sees the files ``paths`` (a task file, its mapping file) and the ``output`` folder
        (None: results not written) as this client does, at the same absolute paths: (what a worker checks again
        before it reads, '') when they do, else (None, which worker does not and why). Connects to the cluster if
        not yet done."""
        self.start()
        folder = os.path.abspath(output) if output is not None else ""
        if folder and self._marker is None:
            self._token = secrets.token_hex(16)
            self._marker = pathlib.Path(folder) / self.MARKER.format(token=self._token)
            self._marker.parent.mkdir(parents=True, exist_ok=True)
            self._marker.write_text(self._token)
        marker = (self._marker.name, self._token) if folder else ("", "")
        seen = tuple((os.path.abspath(p), *file_fingerprint(p), file_content_digest(p)) for p in paths)
        files = SharedFiles(seen, folder, *marker)
        unseen = sorted((worker, why) for worker, why in self.client.run(files.missing).items() if why)
        if not unseen:
            return files, ""
        (worker, why), others = unseen[0], len(unseen) - 1
        return None, f"the Dask worker {worker}{f' (and {others} more)' if others else ''} {why}"

    def start(self):
        if self.workers:  # started already (to ask the workers about a task's files)
            return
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
            raise BatchError(
                f"workers run shoulder_fmu {sorted(set(wrong.values()))}, this client "
                f"{shoulder_fmu.__version__}: install the same version everywhere"
            )
        self.workers = len(versions)

    def submit(self, fn, *args):
        return self.client.submit(fn, *args, pure=False, retries=self.retries)

    def broken(self, exc: BaseException) -> bool:
        return False

    def restart(self):  # pragma: no cover - never broken
        pass

    def close(self):
        if self._marker is not None:
            self._marker.unlink(missing_ok=True)
            self._marker = None
        if self._own and self.client is not None:
            self.client.close()
            self.client = None
        self.workers = 0
