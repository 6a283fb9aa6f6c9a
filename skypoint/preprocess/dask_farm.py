"""The Dask side of skypoint.preprocess.farm: a client on a scheduler or an
embedded LocalCluster, the job in a worker plugin (sent once to each worker,
and by the scheduler to workers that join or restart later), and the task
that runs one batch there. Imported only when a farm starts: a preprocess in
one process never loads distributed."""
from __future__ import annotations

import logging
import os
import time
import uuid
from typing import TYPE_CHECKING, Any, Hashable

from distributed import Client, LocalCluster, WorkerPlugin, as_completed, get_worker

from skypoint import __version__, defaults
from skypoint.errors import FarmError, SkypointError

if TYPE_CHECKING:          # farm imports this module when a farm starts, not the other way round
    from skypoint.preprocess.farm import BatchJob, FarmStats


class DaskFarm:
    """A Dask client on a running scheduler (address) or on an embedded
    LocalCluster of `workers` processes with one thread each (start it
    through skypoint.preprocess.farm.start_farm, which checks the options)."""

    def __init__(self, client, cluster=None):
        self.client, self.cluster = client, cluster

    @classmethod
    def start(cls, workers: int | None = None, scheduler: str | None = None) -> "DaskFarm":
        """Connect to `scheduler` (FarmError within defaults.FARM.connect_timeout_s
        if it does not answer), or start a LocalCluster of `workers` processes."""
        if scheduler:
            address = scheduler if "://" in scheduler else f"tcp://{scheduler}"
            try:
                client = Client(address, timeout=f"{defaults.FARM.connect_timeout_s}s",
                                set_as_default=False)
            except (OSError, TimeoutError, ValueError) as exc:
                raise FarmError(f"no Dask scheduler answers at {address} within "
                                f"{defaults.FARM.connect_timeout_s:g} s ({type(exc).__name__}); start one with "
                                f"`dask scheduler` or check the address") from None
            return cls(client)
        # each worker process's compiled loops get their share of the cores, not all of them
        share = str(max(1, (os.cpu_count() or 1) // workers))
        # ":0": its HTTP server on a free port (8787 may be taken by another cluster: a warning)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR,
                               env={"NUMBA_NUM_THREADS": share, "OMP_NUM_THREADS": share})
        return cls(Client(cluster, set_as_default=False), cluster)

    @property
    def threads(self) -> int:
        """Worker threads the scheduler knows now (at least 1)."""
        return max(1, sum(self.client.nthreads().values()))

    def run(self, job: "BatchJob", items, write, stats: "FarmStats") -> None:
        """run_batches on this farm: the job in a worker plugin, at most
        defaults.FARM.tasks_per_thread tasks per worker thread in flight.
        Each task carries its payload (not a scattered copy on one worker,
        which would die with it): the scheduler holds it until the task
        is done and hands it to another worker if the first one dies."""
        import dask

        name = f"skypoint-{type(job).__name__}-{uuid.uuid4().hex[:10]}"
        t0 = time.perf_counter()
        if not self.client.nthreads():
            try:
                self.client.wait_for_workers(1, timeout=defaults.FARM.worker_wait_s)
            except TimeoutError:
                raise FarmError(f"the scheduler at {self.client.scheduler.address} has no workers after "
                                f"{defaults.FARM.worker_wait_s:g} s; start some with `dask worker "
                                f"{self.client.scheduler.address}`") from None
        try:
            self.client.register_plugin(_JobPlugin(name, job), name=name)
        except Exception as exc:
            raise FarmError(f"the workers cannot take the {type(job).__name__} ({type(exc).__name__}: {exc}); "
                            f"is skypoint {__version__} installed there?") from exc
        stats.setup = time.perf_counter() - t0
        pending = iter(items)
        keys: dict[str, Hashable] = {}
        started: dict[str, tuple[float, float]] = {}
        done = as_completed(loop=self.client.loop)

        def submit() -> bool:
            try:
                key, load = next(pending)
            except StopIteration:
                return False
            t0 = time.perf_counter()
            payload = load()
            t1 = time.perf_counter()
            fut = self.client.submit(_run_task, name, payload, pure=False, retries=defaults.FARM.task_retries,
                                     key=f"{name}-{len(keys)}")
            keys[fut.key] = key
            started[fut.key] = (t1 - t0, time.perf_counter() - t1)
            done.add(fut)
            return True

        try:
            # a batch's columns are the task's data by design: no warning about a large graph
            with dask.config.set({"distributed.admin.large-graph-warning-threshold": "4GB"}):
                for _ in range(self.threads * defaults.FARM.tasks_per_thread):
                    if not submit():
                        break
                for fut in done:
                    t0 = time.perf_counter()
                    try:
                        result, timing = fut.result()
                    except SkypointError:
                        raise
                    except Exception as exc:
                        raise FarmError(f"a {type(job).__name__} task failed on the cluster: "
                                        f"{type(exc).__name__}: {exc}") from exc
                    t1 = time.perf_counter()
                    fut.release()
                    write(keys[fut.key], result)
                    read, sent = started.pop(fut.key)
                    stats.read.append(read)
                    stats.submit.append(sent)
                    stats.gather.append(t1 - t0)
                    stats.write.append(time.perf_counter() - t1)
                    stats.open.append(timing["open"])
                    stats.compute.append(timing["compute"])
                    stats.workers.append(timing["worker"])
                    del result
                    submit()
        finally:
            done.clear()
            try:
                self.client.unregister_worker_plugin(name)
            except Exception:  # the cluster is gone: nothing left to free there
                pass

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def __enter__(self) -> "DaskFarm":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _JobPlugin(WorkerPlugin):
    """Holds a job on a worker and its state, opened by the first task there."""

    def __init__(self, name: str, job: "BatchJob"):
        self.name, self.job, self.state = name, job, None

    def setup(self, worker) -> None:
        self.state = None

    def teardown(self, worker) -> None:
        if self.state is not None:
            try:
                self.job.close(self.state)
            finally:
                self.state = None


def _run_task(name: str, payload: Any) -> tuple[Any, dict[str, Any]]:
    """One batch on a worker: (job.run's result, seconds and worker address)."""
    worker = get_worker()
    plugin = worker.plugins[name]
    t0 = time.perf_counter()
    if plugin.state is None:
        plugin.state = plugin.job.open()
    t1 = time.perf_counter()
    result = plugin.job.run(plugin.state, payload)
    return result, {"open": t1 - t0, "compute": time.perf_counter() - t1, "worker": worker.address}
