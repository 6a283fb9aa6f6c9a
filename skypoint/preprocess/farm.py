"""A per-batch pass over point columns run as tasks on Dask distributed, the
results written by the one process that owns the database.

A pass is a BatchJob: open() builds its per-worker state once (the colouring's
illuminance engine: BVH or shadow-map programs), run(state, payload) is pure
(point columns in, result arrays out), close(state) frees it. The job travels
to each worker once, inside a worker plugin that the scheduler also hands to
workers that join (or are restarted) later; each task then carries only its
batch's columns. run_batches() drives a job over batches either in this
process (farm None: the plain loop) or on a Farm, and calls write(key, result)
here for each batch as it finishes, so the caller keeps its per-batch
transactions and an interrupted run resumes where its commits stopped.

A task whose worker dies is run again elsewhere by the scheduler; since run()
is pure and deterministic (the colouring's sampling is keyed on point
position, not on which process or thread lights it), the rerun gives the same
arrays. distributed is imported only when a Farm starts.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Hashable, Iterable, Protocol

from skypoint.errors import FarmError, InputError

if TYPE_CHECKING:
    from skypoint.preprocess.dask_farm import DaskFarm

#: The environment variable that names a running scheduler (as --scheduler).
SCHEDULER_ENV = "SKYPOINT_SCHEDULER"


class BatchJob(Protocol):
    """A per-batch pass: picklable (it goes to every worker once)."""

    def open(self) -> Any: ...

    def run(self, state: Any, payload: Any) -> Any: ...

    def close(self, state: Any) -> None: ...


@dataclass
class FarmStats:
    """Seconds per task of one run_batches call, in completion order.

    open: building the per-worker state (once per worker, else 0); compute:
    run() on the worker; read: loading the payload here; submit: sending the
    task with it to the scheduler; gather: fetching the result; write: the
    caller's write(); setup: sending the job to the workers (once); wall: the
    whole run."""

    open: list[float] = field(default_factory=list)
    compute: list[float] = field(default_factory=list)
    read: list[float] = field(default_factory=list)
    submit: list[float] = field(default_factory=list)
    gather: list[float] = field(default_factory=list)
    write: list[float] = field(default_factory=list)
    workers: list[str] = field(default_factory=list)
    setup: float = 0.0
    wall: float = 0.0


def run_batches(farm: "DaskFarm | None", job: BatchJob, items: Iterable[tuple[Hashable, Callable[[], Any]]],
                write: Callable[[Hashable, Any], None], stats: FarmStats | None = None) -> FarmStats:
    """Run `job` over `items`, (key, load) pairs whose load() gives the
    batch's payload, calling write(key, result) in this process for each.
    farm None: in this process, one state opened at the first batch and closed
    at the end, batches in order; else on the farm's workers, results written
    in the order they finish."""
    stats = FarmStats() if stats is None else stats
    t0 = time.perf_counter()
    if farm is None:
        _run_here(job, items, write, stats)
    else:
        farm.run(job, items, write, stats)
    stats.wall = time.perf_counter() - t0
    return stats


def _run_here(job: BatchJob, items, write, stats: FarmStats) -> None:
    state = None
    try:
        for key, load in items:
            t0 = time.perf_counter()
            payload = load()
            t1 = time.perf_counter()
            opened = 0.0
            if state is None:
                state = job.open()
                opened = time.perf_counter() - t1
            t2 = time.perf_counter()
            result = job.run(state, payload)
            del payload
            t3 = time.perf_counter()
            write(key, result)
            stats.read.append(t1 - t0)
            stats.open.append(opened)
            stats.compute.append(t3 - t2)
            stats.submit.append(0.0)
            stats.gather.append(0.0)
            stats.write.append(time.perf_counter() - t3)
            stats.workers.append("here")
    finally:
        if state is not None:
            job.close(state)


def check_workers(workers: int | None) -> None:
    """InputError unless workers is None or a whole number >= 1."""
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise InputError(f"--workers must be a whole number of processes, 1 or more, got {workers}")


def start_farm(workers: int | None = None, scheduler: str | None = None) -> "DaskFarm | None":
    """None for no workers and no scheduler, or workers == 1 (the plain
    in-process path); else a connected DaskFarm (skypoint.preprocess.dask_farm).
    The scheduler is SKYPOINT_SCHEDULER's when neither is given. InputError
    for bad workers, FarmError (within defaults.FARM.connect_timeout_s) for a
    scheduler that does not answer."""
    check_workers(workers)
    if workers is not None and scheduler:
        raise InputError("give --workers N or --scheduler ADDRESS, not both")
    if workers is None and not scheduler:
        scheduler = os.environ.get(SCHEDULER_ENV) or None
    if not scheduler and (workers is None or workers == 1):
        return None
    from skypoint.preprocess.dask_farm import DaskFarm

    return DaskFarm.start(workers, scheduler)


__all__ = ["BatchJob", "FarmError", "FarmStats", "check_workers", "run_batches", "start_farm", "SCHEDULER_ENV"]


